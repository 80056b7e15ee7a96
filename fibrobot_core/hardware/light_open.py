"""The lights a rig profile's ``[lights]`` names, opened with their drivers
(:mod:`.light_serial`, :mod:`.light_daq`); a light the profile leaves out is
a :class:`~.lights.Light` without a driver."""

from __future__ import annotations

from collections.abc import Mapping

from fibrobot_core.errors import DeviceError, ParameterError
from fibrobot_core.hardware.light_daq import NidaqLight
from fibrobot_core.hardware.light_serial import AsciiLine, SerialAsciiLight
from fibrobot_core.hardware.lights import Light
from fibrobot_core.hardware.profile_checks import port_of
from fibrobot_core.hardware.profile_lights import SIMULATED, NidaqLightSpec, SerialLightSpec


def open_lights(specs: Mapping[str, object], *, urls: Mapping[str, str] | None = None, daq=None) -> dict[str, Light]:
    """The driven lights of a profile's ``[lights]`` (profile key -> spec), each set to 0 %.

    ``urls`` (profile key -> URL) replaces the "sim" URL of a serial light by the simulator's line;
    ``daq`` is the ``nidaqmx``-shaped module for the NI-DAQmx lights (default: the installed
    ``nidaqmx``; the simulator hands in its simulated DAQ).  Lights on one port share its line."""
    urls = dict(urls or {})
    lines: dict[str, AsciiLine] = {}
    lights: dict[str, Light] = {}
    try:
        for key, spec in specs.items():
            if isinstance(spec, SerialLightSpec):
                url = urls.get(key, spec.url)
                if url == SIMULATED:
                    raise ParameterError(f"{spec.name}: url = \"sim\" is the built-in simulator's LED controller: "
                                         "open the simulated rig (fibrobot --sim, or open_bench)")
                port = port_of(url)
                if port not in lines:
                    lines[port] = AsciiLine(url, baudrate=spec.baudrate, timeout_s=spec.timeout_s,
                                            line_ending=spec.line_ending)
                lights[key] = SerialAsciiLight(spec, lines[port])
            elif isinstance(spec, NidaqLightSpec):
                lights[key] = NidaqLight(spec, daq)
        for light in lights.values():
            if hasattr(light, "start"):
                light.start()
            light.set_intensity_percent(0.0)
    except (DeviceError, ParameterError):
        for light in lights.values():
            light.close()
        for line in lines.values():
            line.close()
        raise
    return lights
