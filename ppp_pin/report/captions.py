"""The report's own words about its scopes: figure captions and section titles, verbatim.

The report page quotes them beside each reproduced figure. §8-§10 show their scopes without a
numbered figure; :data:`SECTION_SCOPES` holds the sentence of the report that describes them.
Quoted from the text of the report (*Advanced Control Systems Report*, Università degli
Studi di Verona), typos included.
"""

from __future__ import annotations

__all__ = ["FIGURE_CAPTIONS", "SECTION_SCOPES", "SECTION_TITLES", "captions_for"]

#: Report section (6-15, the experiments) -> its title (the heading of its first subsection).
SECTION_TITLES: dict[int, str] = {
    6: "Joint Space PD Control with Gravity Compensation",
    7: "Joint Space Inverse Dynamics Control Law",
    8: "Adaptive Control",
    9: "Operational Space PD Control with gravity compensation",
    10: "Operational Space Inverse Dynamic Control law",
    11: "Compliance Control",
    12: "Impedance Control",
    13: "Admittance Control",
    14: "Force Control",
    15: "Parallel Force/Position Control",
}

#: Report figure number -> its caption, for the figures ppp-pin reproduces.
FIGURE_CAPTIONS: dict[int, str] = {
    4: "Position and torque, gravity compensation active",
    5: "Position and torque, gravity compensation not active",
    6: "Position and torque, position not constant",
    9: "Inverse Dynamics, positions and velocities",
    10: 'Inverse Dynamics, positions and velocities with not "true" B, C and g in the control law',
    18: "E.E. position, rest position set to $x_r = 0.51$ along the y direction",
    19: "E.E. position, rest position set to $x_r = 0.4$ along the y direction",
    22: "E.E. position, environmental rest position set to $x_r = [0.2; 0.26; 0.2502]$",
    23: "E.E. position, environmental rest position set to $x_r = [0.2; 0.23; 0.2502]$",
    26: "E.E. position, environmental rest position set to $x_r = [0.3; 0.31; 0.3]$",
    27: "E.E. position, environmental rest position set to $x_r = [0.3; 0.26; 0.3]$",
    30: "E.E. position, f_d and f_e comparison",
    31: "Plots which visualize the equivalence $Kx_e = Kx_r + f_d$ at steady state component "
    "by component",
    34: "E.E. position, f_d and f_e comparison",
    35: "Plots which visualize the equivalence $x_e = x_d + C_F(K(x_r - x_e) + f_d)$ at steady "
    "state component by component",
}

#: Report section -> the sentence describing its scopes, where they have no numbered figure.
SECTION_SCOPES: dict[int, str] = {
    8: "The following scopes represent the parameter estimation $\\hat{\\theta}$ and the "
    "position of the one d.o.f. link",
    9: "the following scopes represent position and torques applied to the joint during the "
    "motion, the desired position was set to [0.3; 0.3; 0.3].",
    10: "the following scopes represent position and velocities of along the x,y,z during the "
    "motion",
}


def captions_for(section: int, figures: tuple[int, ...]) -> list[tuple[str, str]]:
    """``[(source, quoted text)]`` for an experiment: its figures' captions, else the section's
    description of its scopes (``source`` is ``"Figure 9"`` or ``"§10, text"``); empty for
    experiments beyond the report."""
    quoted = [(f"Figure {n}", FIGURE_CAPTIONS[n]) for n in figures if n in FIGURE_CAPTIONS]
    if not quoted and section in SECTION_SCOPES:
        quoted.append((f"§{section}, text", SECTION_SCOPES[section]))
    return quoted
