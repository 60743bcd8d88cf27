"""Chain-routing benchmark: run with ``python benchmarks/bench_routing.py``.

All curves (and the gear table) at 1001 stroke steps of bikes with idlers,
warm, in process, against the same bikes without their idlers (the idler
table and the idler's point removed; the chain then runs straight from the
chainring to the cog).  Target: within 1.5x.
"""

from __future__ import annotations

import copy


import linkage
from _common import best_of
from linkage.bike import Bike


def without_idlers(bike):
    """``bike`` with its idlers removed, and each idler's point where no other body needs it."""
    data = copy.deepcopy(bike.to_dict())
    bodies = [data["frame"], *data["links"]]
    for idler in data["drivetrain"].pop("idlers", []):
        p = idler["point"]
        if sum(p in b["points"] for b in bodies) == 1:  # the idler's own point, not a joint
            data["points"].pop(p)
            for b in bodies:
                if p in b["points"]:
                    b["points"].remove(p)
    return Bike.from_dict(data)


def main() -> None:
    for name in ("high_pivot_idler", "high_pivot_four_bar", "downhill_idler"):
        bike = linkage.examples.load(name)
        plain = without_idlers(bike)
        res = {}
        for label, b in (("idlers", bike), ("none", plain)):
            linkage.analyze(b, steps=1001)
            res[label] = best_of(lambda b=b: linkage.analyze(b, steps=1001), 100)
        ratio = res["idlers"][0] / res["none"][0]
        print(f"{name:20s} all curves, 1001 steps: with idler best {res['idlers'][0] * 1e3:6.2f} ms "
              f"(median {res['idlers'][1] * 1e3:6.2f}), without {res['none'][0] * 1e3:6.2f} ms "
              f"(median {res['none'][1] * 1e3:6.2f}): {ratio:.2f}x   (target < 1.5x)")


if __name__ == "__main__":
    main()
