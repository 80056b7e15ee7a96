"""The fault soak's spec: ``drop=0.05,garble=0.05,error=0.02,disconnect_every=500``.

Rates are per reply of each simulated controller unit (a dropped reply, a
garbled one, a ``:E-1,150`` "command not processable" instead of the
answer); ``disconnect_every=N`` drops the line after every N commands of a
unit (a reopened line works), ``disconnect_after=N`` kills it for good;
``latency`` (s per command) and ``seed`` as on the ``mcssim://`` URL.
"""

from __future__ import annotations

import math

from fibrobot_core.errors import BadInputError
from fibrobot_core.sim.mcs_simulator import Faults

RATES = {"drop": "drop_reply", "garble": "garble", "error": "error_reply"}
COUNTS = {"disconnect_every": "disconnect_every", "disconnect_after": "disconnect_after", "seed": "seed"}
SECONDS = {"latency": "latency_s"}
KNOWN = {**RATES, **COUNTS, **SECONDS}


def parse_faults(text: str) -> dict:
    """The ``Faults`` fields a spec sets (without the seed each unit gets); one clear error naming a bad item."""
    out: dict = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or key not in KNOWN:
            raise BadInputError(f"--faults: {item!r} is not KEY=VALUE with a known key; known: "
                                f"{', '.join(KNOWN)} (e.g. drop=0.05,garble=0.05,error=0.02,disconnect_every=500)")
        try:
            value = float(raw) if key in RATES or key in SECONDS else int(raw)
        except ValueError:
            raise BadInputError(f"--faults: {key}={raw!r} is not a number") from None
        if key in RATES and not (math.isfinite(value) and 0.0 <= value < 1.0):
            raise BadInputError(f"--faults: {key}={raw} must be a rate per reply from 0 to below 1")
        if key in SECONDS and not (math.isfinite(value) and 0.0 <= value <= 1.0):
            raise BadInputError(f"--faults: {key}={raw} must be 0 to 1 s per command")
        if key in COUNTS and (value < 0 if key == "seed" else value < 10):
            raise BadInputError(f"--faults: {key}={raw} must be {'>= 0' if key == 'seed' else 'at least 10 commands'}")
        out[KNOWN[key]] = value
    return out


def faults_for_unit(fields: dict, unit_index: int) -> Faults:
    """The faults of one unit: the spec's, each unit with its own random stream."""
    seed = int(fields.get("seed", 0)) * 1000 + unit_index
    return Faults(**{**fields, "seed": seed})
