"""How exactly pandas' C reader parses decimal text, against Python's correctly rounded float().

mvbench reads whitespace and CSV detection files through pandas when it is loaded; this counts
the tokens whose parsed value differs from float(token) for each ``float_precision`` setting
(pandas < 2's default converter differs in the last place on long decimals, which is why
mvbench.evaluation.files.textparse.pandas_float_options asks for 'round_trip' there).

    python tools/studies/pandas_floats.py [--rows 200000] [--seed 1]
"""
from __future__ import annotations

import argparse
import io
import random
import time
import warnings


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=200_000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    import numpy as np
    import pandas as pd

    rng = random.Random(a.seed)
    vals = [rng.uniform(-100, 100) * 10 ** rng.randint(-5, 8) for _ in range(a.rows)]
    text = "\n".join(f"{v!r} {v:.6f} {v:.3e}" for v in vals)
    exact = np.array([[float(t) for t in line.split()] for line in text.split("\n")])
    print(f"pandas {pd.__version__}, numpy {np.__version__}: {exact.size} tokens (repr, %.6f, %.3e)")
    for fp in (None, "high", "round_trip"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")          # pandas 3 deprecates the option
            t = time.perf_counter()
            got = pd.read_csv(io.StringIO(text), sep=" ", header=None, dtype=np.float64, engine="c",
                              float_precision=fp).to_numpy()
            t = time.perf_counter() - t
        print(f"  float_precision={fp!s:10}  tokens off float(): {int((got != exact).sum()):7d}  ({t:.3f} s)")


if __name__ == "__main__":
    main()
