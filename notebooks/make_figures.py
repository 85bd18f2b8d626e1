"""Make README's pictures and figure data (PNG + JSON in notebooks/figures/).

Run: python notebooks/make_figures.py [--quick] [--only imported_model | devices]
Seeded throughout; --quick uses fewer trials and SQP starts (for a smoke run).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import gough_pin
from gough_pin.calibration.figures import (
    figure3,
    figure4,
    plot_figure3,
    plot_figure4,
    plot_monte_carlo,
)
from gough_pin.calibration.monte_carlo import monte_carlo
from gough_pin.design.plan_plot import plot_plan
from gough_pin.design.planner import make_candidates, plan
from gough_pin.io.fileio import write_json_atomic, write_text_atomic
from gough_pin.kinematics.workspace_sampling import random_feasible_poses
from gough_pin.studies.compare import compare_methods, markdown_table, rows_as_dicts
from gough_pin.studies.sizing import accuracy_curve
from gough_pin.studies.sizing_plot import plot_accuracy_curve
from gough_pin.viewer.plotting import pyplot, save_png

OUT = Path(__file__).resolve().parent / "figures"


def comparison_plot(rows_by_set: dict[str, list], path: Path) -> None:
    fig, axes = pyplot().subplots(1, 2, figsize=(11, 4), dpi=110)
    width = 0.38
    for offset, (label, rows) in enumerate(rows_by_set.items()):
        methods = [r["method"] for r in rows]
        x = np.arange(len(methods)) + (offset - 0.5) * width
        axes[0].bar(x, [r["mc_mean_m"] * 1e3 for r in rows], width, label=label)
        axes[1].bar(x, [r["d_efficiency"] for r in rows], width, label=label)
    for ax in axes:
        ax.set_xticks(np.arange(len(methods)), methods, rotation=20)
    axes[0].set_ylabel("Monte Carlo mean |error| [mm]")
    axes[0].set_yscale("log")
    axes[1].set_ylabel("D-efficiency vs the relaxation")
    axes[1].set_ylim(0, 1.05)
    axes[0].legend(fontsize=8)
    fig.suptitle("18 poses: random, greedy DETMAX, convex, convex + DETMAX, continuous SQP")
    fig.tight_layout()
    save_png(fig, path)


def viewer_screenshot(platform: gough_pin.Platform, path: Path, shown: int = 3) -> None:
    from gough_pin.viewer.screenshot import screenshot
    from gough_pin.viewer.viz import PlatformViewer

    result = plan(platform)
    with PlatformViewer(platform) as viewer:
        viewer.show_poses(result.candidates.poses, "candidates", chosen=False)
        viewer.show_poses(result.poses, "chosen")
        viewer.display(result.poses[shown])
        page = viewer.save_html(OUT / (path.stem + ".html"))
    screenshot(page.as_uri(), path)
    page.unlink()


DEVICE_TARGETS = np.array([[0.25, 0.0, 0.03], [-0.12, 0.21, 0.03], [-0.12, -0.21, 0.03]])


def device_table(platform: gough_pin.Platform, trials: int, path_json: Path,
                 path_md: Path) -> None:
    """README's measuring-device table: full pose vs 3 targets vs 1 target, planned vs
    random, same N = 30 and noise (0.01 mm per coordinate and reading, gaussian)."""
    from gough_pin.calibration.device_experiments import device_monte_carlo
    from gough_pin.measurement.devices import PointsDevice, PoseDevice
    from gough_pin.measurement.simulation import NoiseModel

    noise = NoiseModel(position_m=1e-5, reading_m=1e-5, distribution="gaussian")
    held = random_feasible_poses(platform, 30, seed=99)
    random_poses = random_feasible_poses(platform, 30, seed=5)
    devices = {"full pose (6-DoF probe)": PoseDevice(),
               "3 targets": PointsDevice(DEVICE_TARGETS),
               "1 target": PointsDevice(DEVICE_TARGETS[:1])}
    rows = []
    for name, device in devices.items():
        planned = plan(platform, 30, device=device, noise=noise)
        for label, poses in (("planned", planned.poses), ("random", random_poses)):
            result = device_monte_carlo(platform.geometry, device, poses, held, trials=trials,
                                        perturbation_m=1e-3, noise=noise, seed=0)
            rows.append({"device": name, "poses": label, **result.as_dict(),
                         "unknowns": 42 + 6 + 3 * device.n_targets,
                         "plan_efficiency_bound": planned.certificate.exact_efficiency_bound})
    write_json_atomic(path_json, rows)
    lines = ["| device (frame unknown) | poses | mean parameter error before → after | "
             "held-out prediction error (drawing → calibrated) |", "|---|---|---|---|"]
    for row in rows:
        lines.append(f"| {row['device']} | {row['poses']} | "
                     f"{1e6 * row['before_mean_m']:.0f} µm → {1e6 * row['after_mean_m']:.1f} µm"
                     f" | {1e6 * row['holdout_before_mean_m']:.0f} µm → "
                     f"{1e6 * row['holdout_mean_m']:.1f} µm |")
    write_text_atomic(path_md, "\n".join(lines) + "\n")


def imported_model_screenshot(path: Path) -> None:
    """README's "Bring your own model" picture: the foreign test model with its own meshes."""
    urdf = Path(__file__).resolve().parent.parent / "tests/foreign/leg_chain/hexapod.urdf"
    viewer_screenshot(gough_pin.load_platform(urdf), path, shown=5)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only", choices=["imported_model", "devices"],
                        help="make one picture only (the others stay as they are)")
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    trials = 200 if args.quick else 1000
    if args.only == "imported_model":
        imported_model_screenshot(OUT / "imported_model.png")
        return
    if args.only == "devices":
        device_table(gough_pin.load_platform(), min(trials, 200), OUT / "devices.json",
                     OUT / "devices.md")
        return
    trials = 200 if args.quick else 1000
    OUT.mkdir(parents=True, exist_ok=True)
    platform = gough_pin.load_platform()

    corners = make_candidates(platform, "corners")
    default_plan = plan(platform, 18, candidates=corners)
    plot_plan(default_plan, platform.geometry, OUT / "plan.png")
    selected = default_plan.poses
    random18 = random_feasible_poses(platform, 18, seed=0)
    fig3 = figure3(platform, random18, selected, trials=trials, seed=0,
                   other_random=lambda k: random_feasible_poses(platform, 18, seed=1000 + k),
                   draws=20 if args.quick else 60)
    write_json_atomic(OUT / "figure3.json", fig3.to_dict())
    plot_figure3(fig3, OUT / "figure3.png")
    plot_monte_carlo(fig3.selected, OUT / "monte_carlo_selected.png")

    fig4 = figure4(platform, lambda n: random_feasible_poses(platform, n, seed=n),
                   lambda n: plan(platform, n, candidates=corners).poses,
                   counts=range(8, 51, 3 if args.quick else 1),
                   trials=100 if args.quick else 300, seed=0)
    write_json_atomic(OUT / "figure4.json", fig4.to_dict())
    plot_figure4(fig4, OUT / "figure4.png")

    tables, rows_by_set = [], {}
    for spec in ("corners", "random:10000"):
        rows, _ = compare_methods(platform, 18, candidates=make_candidates(platform, spec),
                                  trials=trials, n_starts=8 if args.quick else 40)
        tables.append(markdown_table(rows))
        rows_by_set[spec] = rows_as_dicts(rows)
    write_json_atomic(OUT / "comparison.json", rows_by_set)
    write_text_atomic(OUT / "comparison.md", "\n".join(tables[0].splitlines() +
                                                       tables[1].splitlines()[2:]) + "\n")
    comparison_plot(rows_by_set, OUT / "comparison.png")
    union = plan(platform, 18, candidates="corners+random:10000")
    write_json_atomic(OUT / "corners_plus_random.json", {
        "candidates": union.candidates.description,
        "chosen_from_corners": int((union.candidate_indices < corners.poses.shape[0]).sum()),
        "log_det": union.observability.log_det,
        "corners_only_log_det": default_plan.observability.log_det,
    })
    # estimators and information: per-leg vs GLS, plans on the surrogate vs the joint one
    study = {}
    for information in ("per-leg", "joint"):
        chosen = plan(platform, 18, candidates=corners, information=information)
        for estimator in ("per-leg", "gls"):
            result = monte_carlo(platform, chosen.poses, trials=trials, seed=0,
                                 estimator=estimator)
            study[f"{information} plan, {estimator} estimator"] = {
                "after_mean_m": result.after_mean, "after_std_m": result.after_std,
                "predicted_std_mean_m": float(result.predicted_std.mean()),
                "simulated_std_mean_m": float(result.simulated_std.mean())}
    write_json_atomic(OUT / "estimators.json", study)
    # how stable the paper's SQP search is across seeds
    sqp = []
    for sqp_seed in range(2 if args.quick else 5):
        chosen = plan(platform, 18, candidates=corners, method="sqp", seed=sqp_seed,
                      n_starts=8 if args.quick else 40)
        sqp.append({"seed": sqp_seed, "log_det": chosen.observability.log_det,
                    "mc_mean_m": monte_carlo(platform, chosen.poses, trials=trials,
                                             seed=0).after_mean})
    write_json_atomic(OUT / "sqp_seeds.json", sqp)
    curve = accuracy_curve(platform, range(8, 81, 8 if args.quick else 4))
    write_json_atomic(OUT / "accuracy.json", curve.as_dict())
    plot_accuracy_curve(curve, OUT / "accuracy.png")
    viewer_screenshot(platform, OUT / "viewer.png")
    imported_model_screenshot(OUT / "imported_model.png")
    device_table(platform, min(trials, 200), OUT / "devices.json", OUT / "devices.md")
    print(json.dumps(fig3.to_dict()["ours_m"], indent=1))
    print((OUT / "comparison.md").read_text())


if __name__ == "__main__":
    main()
