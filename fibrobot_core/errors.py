"""The error hierarchy.  Every message says what was wrong and what to do."""

from __future__ import annotations


class FibrobotError(Exception):
    """Base of every error Fibrobot raises on purpose."""


class BadInputError(FibrobotError, ValueError):
    """An image, array or file that cannot be analysed as given."""


class ParameterError(FibrobotError, ValueError):
    """A parameter set or parameter file that is malformed or out of range."""


class ProfileError(BadInputError):
    """A rig profile that cannot be used as written, or that does not match the
    hardware it names.  ``problems``: one line each, every line naming the
    file and the field; the message is those lines."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class LimitError(FibrobotError, ValueError):
    """A target outside an axis's soft limits or inside a keep-out zone; refused
    before anything reaches the controller."""


class DeviceError(FibrobotError):
    """Something went wrong talking to an instrument."""


class CommTimeout(DeviceError):
    """The instrument did not answer in time: check the cable/network and that it is powered."""


class ProtocolError(DeviceError):
    """The instrument answered something that is not a valid reply (garbled line, wrong reply)."""


class Disconnected(DeviceError):
    """The connection to the instrument was lost; reconnect (positions are stale until then)."""


class NotReferenced(DeviceError):
    """The positioner's physical position is unknown (after a power cycle): find the reference mark first."""


class ControllerError(DeviceError):
    """The controller refused a command with an error code."""

    def __init__(self, channel: int, code: int, name: str, command: str = ""):
        self.channel, self.code, self.name, self.command = channel, code, name, command
        where = "system" if channel < 0 else f"channel {channel}"
        super().__init__(f"controller error {code} ({name}) on {where}" + (f" for {command!r}" if command else ""))
