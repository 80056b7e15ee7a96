"""The default sample of each mode on the simulated rig (a generated scene per seed)."""

from __future__ import annotations

from fibrobot_core.sim.dry_scene import random_dry_scene
from fibrobot_core.sim.scene import random_fiber_scene


def make_scene(mode: str, seed: int):
    """The default scene mix of each mode."""
    if mode == "wet":
        for attempt in range(20):  # a layout that does not fit is drawn again (deterministically)
            try:
                return random_fiber_scene(seed + 100_000 * attempt, n_fibers=8, field_um=(4000.0, 3400.0),
                                          length_um=(1000.0, 2600.0), min_gap_um=200.0)
            except RuntimeError:
                continue
        raise RuntimeError(f"no wet scene fits the field for seed {seed}")
    if mode == "dry-fiber":
        return random_dry_scene(seed, n_bonds=0, n_fibers=7, n_debris=4)
    # bonds of fibers long enough to hold on both sides (SPEC 6.4: d_a 500 µm from the other
    # fiber, d_e 100 µm beyond): the lengths of short softwood fibers, as far as the view allows
    for attempt in range(20):  # a layout that does not fit is drawn again (deterministically)
        try:
            return random_dry_scene(seed + 100_000 * attempt, n_bonds=2, n_fibers=1, n_debris=3,
                                    length_um=(1500.0, 3000.0))
        except RuntimeError:
            continue
    raise RuntimeError(f"no bond scene fits the field for seed {seed}")
