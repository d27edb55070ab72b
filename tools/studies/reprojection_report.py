#!/usr/bin/env python3
"""The reprojection figures of docs/datasets.md: per-camera foot-point medians (px) on the real
data, with and without boxes clipped by the image border, and the MultiviewX+ outsiders' "3d" ->
"2d" error.

    python tools/studies/reprojection_report.py [--data tests/data]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import mvbench
from mvbench.calib.reprojection import foot_point_residuals


def cameras(ds, **kw) -> None:
    r = foot_point_residuals(ds, **kw)
    keep = r[~r["clipped"]]
    for v, cam in enumerate(ds.cameras):
        rv, kv = r[r["view"] == v], keep[keep["view"] == v]
        print(f"  {cam.name:<8} median {kv['err'].median():5.1f} px unclipped ({len(kv)} boxes); "
              f"{rv['err'].median():5.1f} px all ({len(rv)} boxes, {100 * rv['clipped'].mean():.0f} % clipped)")
    print(f"  all cameras: median {keep['err'].median():.1f} px unclipped, {r['err'].median():.1f} px all")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2] / "tests" / "data"))
    data = Path(ap.parse_args().data)
    for name, kw in (("wildtrack", {}), ("wildtrack", {"intrinsics": "original"}), ("multiviewx_demo_v1", {})):
        print(f"{name} {kw or ''}")
        cameras(mvbench.load_dataset(data / name, **kw))
    ds = mvbench.load_dataset(data / "multiviewx_plus_demo")
    errs = [np.linalg.norm(ds.cameras[v].project(w[None])[0] - uv)
            for f in ds.outside_frames for o in ds.outside(f)
            for v, (uv, w) in enumerate(zip(o.standing_points, o.world_points)) if uv is not None]
    print(f"multiviewx_plus_demo outsiders: {len(errs)} observations, \"3d\" -> \"2d\" median "
          f"{np.median(errs):.2f} px, max {np.max(errs):.2f} px")


if __name__ == "__main__":
    main()
