"""``gough-pin compare``: planning methods side by side: indices, certificate, time
and Monte Carlo error."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from gough_pin.cli.options import (
    PLATFORM_HELP,
    add_candidate_options,
    add_device_options,
    add_noise_options,
    candidates_of,
    check_plan_size,
    check_trials,
    forward_options,
    integer,
    noise_of,
    platform_inputs,
    platform_of,
)
from gough_pin.io.fileio import check_distinct, require_suffix

#: ``--n-starts`` default (SQP multistarts).
DEFAULT_N_STARTS = 40
EPILOG = "example: gough-pin compare --candidates corners --trials 1000 --out cmp.json"


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``compare`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    seed = integer(0)
    compare = add("compare", cmd_compare, "compare planning methods: indices, certificate, time "
                  "and Monte Carlo error")
    compare.add_argument("--urdf", help=PLATFORM_HELP)
    compare.add_argument("-n", type=integer(1), default=18, help="number of poses per plan")
    add_candidate_options(compare)
    compare.add_argument("--methods", help="comma-separated methods; method:criterion picks "
                         "a criterion, method@per-leg the per-leg estimator for its Monte "
                         "Carlo (default: random,detmax,convex,convex-detmax,convex-detmax@per-leg,"
                         "convex-detmax:A,convex-detmax:I,sqp; with a device: random,detmax,"
                         "convex,convex-detmax)")
    compare.add_argument("--trials", type=integer(2), default=1000,
                         help="Monte Carlo trials per method")
    compare.add_argument("--n-starts", type=integer(1), default=DEFAULT_N_STARTS,
                         help="SQP multistarts (method sqp)")
    add_noise_options(compare)
    add_device_options(compare)
    compare.add_argument("--seed", type=seed, default=0, help="random seed")
    compare.add_argument("--out", required=True, help="JSON to write (.json)")
    compare.epilog = EPILOG
    return compare


def cmd_compare(args: argparse.Namespace) -> int:
    from gough_pin.io.fileio import write_json_atomic
    from gough_pin.studies.compare import (
        compare_methods,
        markdown_table,
        rows_as_dicts,
        validate_methods,
    )

    require_suffix(args.out, (".json",), "--out")
    check_distinct({**platform_inputs(args), "--targets": args.targets}, {"--out": args.out})
    from gough_pin.cli import devices as cli_devices
    from gough_pin.errors import DesignError
    from gough_pin.studies.compare import DEFAULT_METHODS
    from gough_pin.studies.device_compare import DEVICE_METHODS

    device = cli_devices.device_of(args)
    listed = DEFAULT_METHODS if device is None else DEVICE_METHODS
    methods = validate_methods(listed if args.methods is None else
                               [m.strip() for m in args.methods.split(",") if m.strip()])
    if args.n_starts != DEFAULT_N_STARTS and not any(
            m.partition("@")[0].partition(":")[0] == "sqp" for m in methods):
        raise DesignError("--n-starts is the number of SQP multistarts: no method is sqp")
    check_plan_size(f"-n {args.n:,}", args.n)
    check_trials(args.trials, args.n)
    platform = platform_of(args)
    if device is not None:
        from gough_pin.studies.device_compare import compare_device_methods

        cli_devices.refuse_unsupported(args, "compare")  # e.g. a ballbar's --device-frame
        cli_devices.refuse_known_unknowns(args, "compare")
        rows = compare_device_methods(
            platform, device, cli_devices.device_holdout_poses(platform, args.seed), args.n,
            candidates_of(args, platform), methods, args.trials, args.seed, noise_of(args),
            encoder_gains=forward_options(args)["encoder_gains"])
    else:
        rows, _ = compare_methods(platform, args.n, candidates=candidates_of(args, platform),
                                  methods=methods, trials=args.trials, seed=args.seed,
                                  n_starts=args.n_starts, noise=noise_of(args))
    if all(row.failed for row in rows):
        reasons = sorted({row.error for row in rows})
        raise DesignError(f"every method failed, nothing written: {'; '.join(reasons[:3])}"
                          + (f" (and {len(reasons) - 3} other reasons)" if len(reasons) > 3
                             else ""))
    table = markdown_table(rows)
    write_json_atomic(args.out, {"platform": str(platform.source), "rows": rows_as_dicts(rows),
                                 "markdown": table})
    print(table)
    if device is not None:  # a device fit is defined up to its gauge: say how it is scored
        print(f"note: MC error: the mean |parameter error| of each {device.kind}-device "
              "calibration after aligning it to its simulated truth over the frames the "
              "device leaves free (the truth's gauge)")
    print(f"wrote {args.out}")
    return 0
