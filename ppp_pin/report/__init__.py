"""``ppp-pin report``: the whole report reproduced and verified, as one page.

:func:`build_report` runs every experiment, writes their result files (INTERFACE.md) and
scopes, bakes each experiment's meshcat animation into a standalone page, checks every number
the report prints (:mod:`ppp_pin.checks`), and writes ``index.html`` — following the
report's order: sections 1-5 (the model), 6-15 (the experiments), the verification table and
the errata — plus ``verification.json``. The page needs no network, no display and no server.

The package: :mod:`.build` (running and writing), :mod:`.model_page` (sections 1-5),
:mod:`.sections` (sections 6-15, the verification table, the errata), :mod:`.style` (the page
around them), :mod:`.html` (the HTML pieces) and :mod:`.captions` (the report's own words).
"""

from ppp_pin.report.build import ANIMATION_FPS, ANIMATIONS_DIR, ReportOutcome, build_report

__all__ = ["ANIMATIONS_DIR", "ANIMATION_FPS", "ReportOutcome", "build_report"]
