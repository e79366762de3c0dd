"""The controller's parts, each testable without SUMO (docs/ARCHITECTURE.md).

- :mod:`records`: per-vehicle state, the ramp vehicle's phase, attempts, statistics;
- :mod:`commands`: what the parts ask SUMO to do, as data; the controller applies them;
- :mod:`queue`: a site's ramp queue (managed, or the user's own demand);
- :mod:`release`: the release rule's scan of the AV lane (Eqs. 8-11), with skip-ahead;
- :mod:`appendix_a`: the watch on b after each merge (Appendix A);
- :mod:`site`: one merge site's state machine (release, approach, region rules, gate);
- :mod:`lineup`: the AV lane's line-up and each AV's state;
- :mod:`acc_loop`: the ACC law for every AV whose update is not an exact no-op.

:class:`sumo_hov.control.controller.HovController` runs them as the phases of a step.
"""
