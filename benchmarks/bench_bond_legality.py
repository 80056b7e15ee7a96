"""Bond legality (SPEC 3.4 and 6.2) on generated bonds and non-bonds.

    python benchmarks/bench_bond_legality.py [--scenes 10]

Bonds: two fibers crossing once at 40-90 degrees (the dry-scene generator).
Non-bonds: separate fibers, two fibers lying along each other over a
stretch (an overlap), and three fibers crossing near one point.  Each is
rendered in the top view at 2.24 µm/px and analysed; an answer is correct
when the object there is classed "bond" exactly for the bonds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fibrobot_core.analysis import analyze_image  # noqa: E402
from fibrobot_core.sim.dry_scene import random_dry_scene  # noqa: E402
from fibrobot_core.sim.render import render_top_view  # noqa: E402
from fibrobot_core.sim.scene import FiberModel, FiberScene, curly_centerline  # noqa: E402

UM_PER_PX = 2.24


def _fiber(xy: np.ndarray, width: float, rng) -> FiberModel:
    return FiberModel(np.column_stack([xy, np.full(len(xy), width / 2)]), width,
                      np.full(len(xy), rng.uniform(80, 200)))


def classes_at(scene: FiberScene, points_um: list[np.ndarray]) -> list[str]:
    image, _ = render_top_view(scene, um_per_px=UM_PER_PX, image_shape=(1600, 1800))
    objects = analyze_image(image, um_per_px=UM_PER_PX, mode="bond").objects
    out = []
    for p in points_um:
        uv = np.asarray(p[:2]) / UM_PER_PX
        best = min(objects, key=lambda o: np.min(np.linalg.norm(
            np.column_stack(np.nonzero(o.mask))[:, ::-1] + [o.bbox_px[0], o.bbox_px[1]] - uv, axis=1)))
        out.append(best.object_class)
    return out


def overlap(rng) -> FiberScene:
    """Two fibers sharing a 300-600 µm stretch side by side, then parting."""
    w1, w2 = rng.uniform(20, 45, 2)
    base = curly_centerline(rng, 1600.0, step_um=4.0, curl_deg_per_mm=30.0)
    base = base - base.mean(axis=0) + [2000.0, 1800.0]
    n = len(base)
    k0, k1 = int(0.35 * n), int(0.35 * n + rng.uniform(300, 600) / 4)
    normal = np.array([[0.0, -1.0], [1.0, 0.0]]) @ (base[k1] - base[k0]) / np.linalg.norm(base[k1] - base[k0])
    offset = np.zeros(n)
    gap = (w1 + w2) / 2 * 0.7  # touching along the stretch
    ramp = np.clip((np.arange(n) - k1) / 40.0, 0, None) ** 1.5 * 60 + np.clip((k0 - np.arange(n)) / 40.0, 0,
                                                                                  None) ** 1.5 * 60
    offset = gap + ramp
    second = base + offset[:, None] * normal
    return FiberScene((_fiber(base, w1, rng), _fiber(second, w2, rng)), (4000.0, 3600.0))


def triple(rng) -> FiberScene:
    """Three straight-ish fibers crossing within 30 µm of one point."""
    fibers = []
    centre = np.array([2000.0, 1800.0])
    for k in range(3):
        a = np.radians(k * 60 + rng.uniform(-10, 10))
        t = np.linspace(-700, 700, 351)[:, None]
        xy = centre + rng.uniform(-15, 15, 2) + t * [np.cos(a), np.sin(a)]
        fibers.append(_fiber(xy, rng.uniform(20, 40), rng))
    return FiberScene(tuple(fibers), (4000.0, 3600.0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=10)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    tally = {}

    def count(kind: str, got: list[str], want_bond: bool) -> None:
        right = sum((g == "bond") == want_bond for g in got)
        r, n = tally.get(kind, (0, 0))
        tally[kind] = (r + right, n + len(got))

    for seed in range(args.scenes):
        scene = random_dry_scene(seed, n_bonds=2, n_fibers=3, n_debris=4, field_um=(3800.0, 3400.0))
        bonded = {i for b in scene.bonds for i in (b.primary, b.secondary)}
        count("bonds", classes_at(scene, [np.asarray(b.crossing_um) for b in scene.bonds]), True)
        singles = [f.centerline_um[len(f.centerline_um) // 2] for i, f in enumerate(scene.fibers) if i not in bonded]
        count("separate fibers", classes_at(scene, singles), False)
        count("overlaps", classes_at(overlap(rng), [np.array([2000.0, 1800.0])]), False)
        count("triple crossings", classes_at(triple(rng), [np.array([2000.0, 1800.0])]), False)
    total_r = sum(r for r, _n in tally.values())
    total_n = sum(n for _r, n in tally.values())
    for kind, (r, n) in tally.items():
        print(f"  {kind:<18} {r}/{n} correct")
    print(f"bond legality: {total_r}/{total_n} = {100 * total_r / total_n:.1f}% correct (target >= 95%)")


if __name__ == "__main__":
    main()
