"""``gough-pin compare``: planning methods side by side: indices, certificate, time
and Monte Carlo error."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from gough_pin.cli.options import (
    PLATFORM_HELP,
    candidates_of,
    check_plan_size,
    check_trials,
    integer,
    platform_inputs,
    platform_of,
)
from gough_pin.fileio import check_distinct, require_suffix

EPILOG = "example: gough-pin compare --candidates corners --trials 1000 --out cmp.json"


def add_parser(add: Callable[..., argparse.ArgumentParser]) -> argparse.ArgumentParser:
    """Register ``compare`` with the ``add(name, handler, help)`` of
    :func:`gough_pin.cli.build_parser`."""
    seed = integer(0)
    compare = add("compare", cmd_compare, "compare planning methods: indices, certificate, time "
                  "and Monte Carlo error")
    compare.add_argument("--urdf", help=PLATFORM_HELP)
    compare.add_argument("-n", type=integer(1), default=18, help="number of poses per plan")
    compare.add_argument("--candidates", default="corners",
                         help="corners | boundary | vertices | random:K | poses.csv, or a "
                         "union with +; corners too few for N fall back to the vertices "
                         "of the feasible set")
    compare.add_argument("--units", help="units of a --candidates CSV's unitless columns, e.g. "
                      "mm,deg (default m,rad; header suffixes such as x_mm win)")
    compare.add_argument("--methods", default="random,detmax,convex,convex-detmax,"
                         "convex-detmax@per-leg,convex-detmax:A,convex-detmax:I,sqp",
                         help="comma-separated methods; method:criterion picks a criterion, "
                         "method@per-leg the per-leg estimator for its Monte Carlo")
    compare.add_argument("--trials", type=integer(2), default=1000,
                         help="Monte Carlo trials per method")
    compare.add_argument("--n-starts", type=integer(1), default=40, help="SQP multistarts")
    compare.add_argument("--seed", type=seed, default=0, help="random seed")
    compare.add_argument("--out", required=True, help="JSON to write (.json)")
    compare.epilog = EPILOG
    return compare


def cmd_compare(args: argparse.Namespace) -> int:
    from gough_pin.design.compare import (
        compare_methods,
        markdown_table,
        rows_as_dicts,
        validate_methods,
    )
    from gough_pin.fileio import write_json_atomic

    require_suffix(args.out, (".json",), "--out")
    check_distinct(platform_inputs(args), {"--out": args.out})
    methods = validate_methods([m.strip() for m in args.methods.split(",") if m.strip()])
    check_plan_size(f"-n {args.n:,}", args.n)
    check_trials(args.trials, args.n)
    platform = platform_of(args)
    rows, _ = compare_methods(platform, args.n, candidates=candidates_of(args, platform),
                              methods=methods,
                              trials=args.trials, seed=args.seed, n_starts=args.n_starts)
    if all(row.failed for row in rows):
        from gough_pin.errors import DesignError

        reasons = sorted({row.error for row in rows})
        raise DesignError(f"every method failed, nothing written: {'; '.join(reasons[:3])}"
                          + (f" (and {len(reasons) - 3} other reasons)" if len(reasons) > 3
                             else ""))
    table = markdown_table(rows)
    write_json_atomic(args.out, {"platform": str(platform.source), "rows": rows_as_dicts(rows),
                                 "markdown": table})
    print(table)
    print(f"wrote {args.out}")
    return 0
