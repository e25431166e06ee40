"""Field-editing latency: what one edit of a FieldEditSession costs (set a constraint in a
new face, change a direction, remove one, move one; each followed by the new field), at
~50k and ~500k faces (bumpy subdivided), with the cost of a fresh design with the same
constraints measured in the same run.

Usage: python bench/bench_editing.py [max_faces]
Targets (issue 24): an edit under 50 ms at 50k faces and under 0.5 s at 500k.
"""

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
import core  # noqa: E402
from bench_foundation import subdivision_levels  # noqa: E402


def timed(fn):
    t, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - t, time.process_time() - c


def main(max_faces=700_000):
    print(f"load average at the start: {os.getloadavg()[0]:.2f} (2-core machine); wall / CPU milliseconds, "
          "median of 5 edits of each kind")
    print(f"{'faces':>10}{'first field':>16}{'set new':>16}{'direction':>16}{'remove':>16}{'move':>16}"
          f"{'fresh design':>16}{'factorized':>11}")
    for V, F in subdivision_levels("bumpy.off", 30_000, max_faces):
        bundle = core.FaceTangentBundle(core.TriMesh(V, F))
        rng = np.random.default_rng(0)
        session = core.FieldEditSession(bundle, 4)
        spaces = [int(s) for s in rng.choice(bundle.n_spaces, 40, replace=False)]
        for s in spaces[:10]:
            session.set(s, np.exp(1j * rng.uniform(0, 6)))
        first = timed(session.field)
        rows = {}
        new = iter(spaces[10:])
        for kind in ("set new", "direction", "remove", "move"):
            times = []
            for _ in range(5):
                if kind == "set new":
                    edit = lambda: session.set(next(new), np.exp(1j * rng.uniform(0, 6)))  # noqa: E731
                elif kind == "direction":
                    s = int(rng.choice(session.constraints[0]))
                    edit = lambda s=s: session.set(s, np.exp(1j * rng.uniform(0, 6)))  # noqa: E731
                elif kind == "remove":
                    s = int(session.constraints[0][-1])
                    edit = lambda s=s: session.remove(s)  # noqa: E731
                else:
                    s = int(session.constraints[0][0])
                    edit = lambda s=s: session.move(s, next(new))  # noqa: E731
                times.append(timed(lambda: (edit(), session.field())))
            rows[kind] = np.median(np.array(times), axis=0)
        spaces_now, targets, _ = session.constraints
        fresh = timed(lambda: core.power_field(bundle, 4, spaces_now, np.exp(1j * np.angle(targets) / 4)))
        cells = [first] + [rows[k] for k in ("set new", "direction", "remove", "move")] + [fresh]
        print(f"{len(F):>10,}" + "".join(f"{1000 * w:>8.0f}{1000 * c:>8.0f}" for w, c in cells)
              + f"{session.factorizations:>11}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 700_000)
