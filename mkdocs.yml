site_name: ppp-pin
site_description: Kinematics, dynamics and control of URDF robots on Pinocchio, the PPP report reproduced and verified.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
  highlightjs: false
nav:
  - Home: index.md
  - The interface: interface.md
  - Errata of the report: errata.md
  - API reference:
      - ppp_pin: api/package.md
      - robot: api/robot.md
      - robots and cards: api/robots.md
      - state: api/state.md
      - kinematics: api/kinematics.md
      - dynamics: api/dynamics.md
      - symbolic: api/symbolic.md
      - trajectory: api/trajectory.md
      - environment: api/environment.md
      - sim: api/sim.md
      - control: api/control.md
      - experiments: api/experiments.md
      - theory and analysis: api/theory.md
      - plotting: api/plotting.md
      - viewer: api/viewer.md
      - studies and the command line: api/studies.md
      - report and verification: api/report.md
      - errors: api/errors.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # "q0, dq0: ..." documents two parameters in one line (ppp_pin.sim): not an error
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
