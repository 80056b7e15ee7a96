"""The sample's metadata, entered per run and stored with every test (issue 17): what was tested, as
the statistics must group it.  Checked when entered: a humidity outside 0-100 %, a temperature no lab
keeps, an unknown key, or an over-long text is refused with the key named."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from fibrobot_core.errors import BadInputError

MAX_TEXT = 500


@dataclass(frozen=True)
class SampleMetadata:
    pulp: str = ""  # e.g. "unbleached softwood kraft"
    treatment: str = ""  # e.g. "PFI-refined 2000 revolutions"
    batch: str = ""
    conditioning: str = ""  # e.g. "23 °C, 50 % RH, 24 h (ISO 187)"
    humidity_percent: float | None = None  # relative humidity during the tests
    temperature_C: float | None = None
    notes: str = ""

    def to_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v not in ("", None)}


NUMERIC = {"humidity_percent": (0.0, 100.0), "temperature_C": (-20.0, 60.0)}


def sample_metadata(values: dict) -> SampleMetadata:
    """A :class:`SampleMetadata` from ``values`` (key -> text or number), each checked."""
    known = {f.name for f in fields(SampleMetadata)}
    out = {}
    for key, raw in values.items():
        if key not in known:
            raise BadInputError(f"sample metadata: unknown key {key!r}; known: {', '.join(sorted(known))}")
        if key in NUMERIC:
            lo, hi = NUMERIC[key]
            try:
                value = float(raw)
            except (TypeError, ValueError):
                raise BadInputError(f"sample metadata: {key} must be a number, got {raw!r}") from None
            if not math.isfinite(value) or not lo <= value <= hi:
                raise BadInputError(f"sample metadata: {key} {value:g} is outside {lo:g} .. {hi:g}")
            out[key] = value
        else:
            text = str(raw).strip()
            if len(text) > MAX_TEXT:
                raise BadInputError(f"sample metadata: {key} is {len(text)} characters; at most {MAX_TEXT}")
            out[key] = text
    return SampleMetadata(**out)


def parse_pairs(pairs: list[str]) -> SampleMetadata:
    """``["pulp=softwood kraft", "humidity_percent=50"]`` (the CLI's ``--sample``)."""
    values = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise BadInputError(f"--sample {pair!r}: give KEY=VALUE, e.g. --sample humidity_percent=50")
        values[key.strip()] = value
    return sample_metadata(values)
