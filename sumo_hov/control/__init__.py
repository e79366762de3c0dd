"""The controller's parts, each testable without SUMO (docs/ARCHITECTURE.md).

- :mod:`records`: per-vehicle state, the ramp vehicle's phase, attempts, statistics;
- :mod:`commands`: what the parts ask SUMO to do, as data; the controller applies them;
- :mod:`queue`: a site's ramp queue (managed, or the user's own demand);
- :mod:`release`: the release rule's scan of the AV lane (Eqs. 8-11), with skip-ahead;
- :mod:`appendix_a`: the watch on b after each merge (Appendix A);
- :mod:`site_logic`: one merge site's state machine (release, approach, region rules, gate);
- :mod:`lineup`: the AV lane's line-up and each AV's state;
- :mod:`changes`: when the line-up must be read from SUMO again;
- :mod:`admission`: departures and arrivals, taking control of AVs and handing it back;
- :mod:`policing`: who may be on the AV lane, and teleports (:class:`policing.ControlError`);
- :mod:`leaving`: AVs whose route leaves the AV lane, where and when they leave;
- :mod:`ramp_demand`: the ramp vehicles of a user's own demand, and its samples;
- :mod:`acc_loop`: the ACC law for every AV whose update is not an exact no-op;
- :mod:`results`: the AV lane's and each site's metrics (:func:`results.lane_summary`);
- :mod:`arguments`, :mod:`ports`: the controller's checked arguments, and what it needs of a session.

:class:`sumo_hov.control.controller.HovController` runs them as the phases of a step.
"""
