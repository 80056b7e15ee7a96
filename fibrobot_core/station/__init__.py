"""The station: one Qt-free object behind the GUI, the CLI and scripts.

:class:`~fibrobot_core.station.station.Station` opens a rig from its profile
(simulated or real), holds the mode, the calibrations in use, the imaging
settings, the run folder, and runs detection, cycles, jogs and the stop; its
psygnal events (:class:`~fibrobot_core.station.events.StationEvents`) are
what the GUI re-emits as Qt signals.  See docs/architecture.md.
"""
