"""antig's command line: argument parsing, progress and exit codes; no physics.

Exit codes (:data:`antig.outputs.EXIT_CODES`, docs/outputs.md): 0 done, 1 internal
error, 2 bad input, 3 infeasible, 4 solver failure, 5 output locked, not writable or
disk full, 130 and 143 interrupted. Commands: ``simulate``, ``validate``, ``walls``,
``solve``, ``sensitivity``, ``check``, ``cache``.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import signal
import warnings
import textwrap
import sys
from dataclasses import replace
from pathlib import Path

from . import __version__
from .outputs import SIGNALLED, OutputError, Terminated, check_out_dir, output_lock, output_set

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_BAD_INPUT = 2
EXIT_INFEASIBLE = 3
EXIT_SOLVER_FAILURE = 4
EXIT_OUTPUT = 5
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143

_EPILOG = """Examples:
  antig simulate problems/ror-7g.toml --out out/ror-7g   simulate a problem
  antig solve problems/ror-7g.toml --out out/solve   optimise the suit schedule
  antig sensitivity problems/ror-7g.toml --params A,B --out out/sens   the optimum's sensitivities
  antig check problems/ror-7g.toml   validate a problem file, stop before any work
  antig validate                    the model against published physiology
  antig walls                       the seed aorta's wall law at stretch 1.1, 1.2, 1.5, 2.0
  antig walls --stretch 1.3 1.45    other stretches
  antig walls --json                the same table as JSON
  antig cache clear                 empty the compiled-derivative cache
"""


def _cmd_walls(args: argparse.Namespace) -> int:
    from .reports import aortic_wall_table, format_wall_table, wall_table_records

    rows = aortic_wall_table(args.stretch)
    if args.json:
        print(json.dumps(wall_table_records(rows), indent=2))
    else:
        print(format_wall_table(rows), end="")
    return EXIT_OK


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .problem import load_problem

    problem = load_problem(args.problem, suit_override=args.suit, fidelity_override=args.fidelity)
    if problem.suit == "optimize":
        print(f"antig simulate: {problem.file.name} is an optimisation problem (antig solve); "
              "simulating its standard G-valve baseline", flush=True)
        problem = replace(problem, suit="standard")
    out = check_out_dir(args.out)
    # an earlier output set of antig's in DIR is replaced (simulate always overwrote its files)
    with output_lock(out), output_set(out, force=True) as tmp:
        return _simulate_into(problem, tmp, out)


def _simulate_into(problem, tmp: Path, out: Path) -> int:
    import time

    from .model.dae import build_dae
    from .simulate import simulate

    print(f"antig simulate: {problem.name} ({problem.profile.describe()}; suit "
          f"{problem.suit if isinstance(problem.suit, str) else 'schedule'}; {problem.fidelity}; "
          f"model {problem.model.name})", flush=True)
    t0 = time.perf_counter()
    if problem.posture == "seated":
        dae = build_dae(problem.model, problem.fidelity)
        print(f"  model built and resting state found in {time.perf_counter() - t0:.2f} s", flush=True)
    else:
        from .posture import problem_dae

        dae = problem_dae(problem)
        print(f"  model built, {problem.posture} with the legs in line with the trunk, from the supine "
              f"steady state (found in {time.perf_counter() - t0:.2f} s)", flush=True)
    dt = min(problem.dt_s, 0.005) if problem.fidelity == "pulsatile" else problem.dt_s
    result = simulate(dae, problem.profile, suit=problem.suit,
                      pressure_breathing=problem.pressure_breathing, t_end=problem.t_end_s, dt=dt,
                      lbnp=problem.lbnp)
    print(f"  simulated {result.t[-1] - result.t[0]:.1f} s in {result.info['wall_time_s']:.2f} s", flush=True)
    files = result.write(tmp)
    from .plots import plot_simulation
    from .validate import IOP_MMHG

    png = tmp / "simulation.png"
    # the eye-level line at the model's intraocular pressure (the legacy 21 mmHg without [head])
    iop = problem.model.head.intraocular_pressure if problem.model.head is not None else IOP_MMHG
    plot_simulation(result, png, threshold_mmHg=iop)
    files["plot"] = png
    s = result.summary()
    print(f"  min eye-level pressure {s['min_p_eye_mmHg']:.1f} mmHg at {s['t_min_p_eye_s']:.1f} s; "
          f"max heart rate {s['max_hr_per_min']:.0f} /min; min cardiac output {s['min_co_L_per_min']:.2f} L/min")
    for k, p in files.items():
        print(f"  wrote {out / p.name}")
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    import time

    from .model import load_model
    from .model.dae import build_dae
    from .validate import ValidationHarness, format_results, write_results_csv

    t0 = time.perf_counter()
    spec = load_model(args.model)
    print(f"antig validate: model {spec.name} ({args.fidelity}) against the data set validation/data.csv "
          "(band rule, split and protocols: docs/calibration.md); simulating each protocol once...", flush=True)
    harness = ValidationHarness(build_dae(spec, args.fidelity), dt=0.01 if args.fidelity == "pulsatile" else 0.1)
    results = harness.run()
    ladder = harness.ladder()
    print(format_results(results, ladder))
    if args.out:
        with output_lock(args.out), output_set(args.out, force=True) as tmp:
            path = write_results_csv(results, tmp)
        print(f"  wrote {Path(args.out) / path.name}")
    print(f"  {len(results)} rows, {harness.runs_simulated} protocol runs and {harness.bisections} tolerance "
          f"bisections in {time.perf_counter() - t0:.1f} s")
    return EXIT_OK


def _cmd_check(args: argparse.Namespace) -> int:
    from .api import load_problem

    prob = load_problem(args.problem, intervals=args.intervals)
    kind = "optimisation" if prob.is_optimisation else "simulation"
    print(f"antig check: {prob.file}: a valid {kind} problem ({prob.profile.describe()}; model {prob.model.name}; "
          f"{prob.fidelity})")
    return EXIT_OK


def _cmd_solve(args: argparse.Namespace) -> int:
    from .ocp.settings import load_optimization_problem

    op = load_optimization_problem(args.problem, intervals=args.intervals)
    # refuse to clobber, and check the folder can be written, before spending the solve
    with output_lock(args.out), output_set(args.out, force=args.force) as tmp:
        return _solve_into(op, args, tmp)


def _solve_into(op, args: argparse.Namespace, tmp: Path) -> int:
    from .ocp.constraint import MARGIN_TOL_MMHG
    from .ocp.design import solve
    from .ocp.export import public_status, write_result

    st = op.settings
    say = (lambda *a, **k: None) if args.quiet else (lambda *a, **k: print(*a, **k, flush=True))
    say(f"antig solve: {op.problem.name} ({op.problem.profile.describe()}; {st.signal} >= "
        f"{st.min_mmHg} mmHg; {st.bladders} bladders; {st.intervals} intervals)")
    res = solve(op, verbose=not args.quiet)
    files = write_result(res, tmp, force=True)
    status = public_status(res.status, res.solver.get("return_status"))
    say(f"  status {status}; effort {res.effort_kPa2_s:.1f} kPa^2 s (standard valve "
        f"{res.baselines['standard']['effort_kPa2_s']:.1f}, none 0); re-simulated min margin "
        f"{res.min_margin_mmHg:.2f} mmHg at {res.t_min_margin_s:.2f} s (standard "
        f"{res.baselines['standard']['min_margin_mmHg']:.2f}, none {res.baselines['none']['min_margin_mmHg']:.2f})")
    if status in ("optimal", "acceptable") and -MARGIN_TOL_MMHG <= res.min_margin_mmHg < 0:
        say(f"  the margin is negative but within the {MARGIN_TOL_MMHG:g}-mmHg tolerance, and accepted: the NLP holds "
            "the threshold at its collocation points, and the 0.01-s re-simulation dips between them by the "
            "discretisation error (a larger shortfall raises the threshold locally and re-solves)")
    if res.maneuver:
        mv = res.maneuver
        above = "" if mv["time_above_s"] is None else f", {mv['time_above_s']:.2f} s above {mv['level_g']:g} G"
        say(f"  maneuver {mv['kind']}: {mv['objective']:.4g} {mv['objective_unit']}; peak {mv['peak_g']:.2f} G, "
            f"max onset {mv['max_onset_g_per_s']:.2f} G/s (limit {mv['onset_limit_g_per_s']:g}){above}")
    if res.violation and res.violation.get("converged", True):
        say(f"  smallest achievable violation {res.violation['max_violation_mmHg']:.2f} mmHg at "
            f"{res.violation['t_max_violation_s']:.2f} s")
    elif res.violation:
        say(f"  the elastic re-solve did not converge ({res.solver.get('elastic', {}).get('return_status')}): "
            "the smallest achievable violation is not known")
    say(f"  IPOPT {res.solver['return_status']}, {res.solver['iterations']} iterations, "
        f"{res.solver['solve_time_s']:.1f} s")
    for p in files.values():
        say(f"  wrote {Path(args.out) / p.name}")
    for msg in res.messages:  # warnings a user must see, also with --quiet
        print(f"antig solve: {msg}", file=sys.stderr)
    if status == "failed":
        print(f"antig solve: solver failure ({res.solver['return_status']}); files written to {args.out}",
              file=sys.stderr)
    elif status == "infeasible":  # the verdict on stderr, also with --quiet
        v = res.violation or {}
        print(f"antig solve: infeasible: smallest achievable violation {v.get('max_violation_mmHg', float('nan')):.2f} "
              f"mmHg at {v.get('t_max_violation_s', float('nan')):.2f} s; files written to {args.out}", file=sys.stderr)
    elif status == "acceptable":
        print("antig solve: IPOPT stopped at its acceptable tolerance (Solved_To_Acceptable_Level), not its "
              "tolerance: the optimum is less precise than asked", file=sys.stderr)
    return {"optimal": EXIT_OK, "acceptable": EXIT_OK, "infeasible": EXIT_INFEASIBLE}.get(status, EXIT_SOLVER_FAILURE)


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    from .ocp.settings import load_optimization_problem

    out = Path(args.out)
    if out.exists() and out.is_dir() and any(out.iterdir()) and not args.force:
        raise FileExistsError(f"{out}: exists and is not empty (use --force to overwrite)")
    op = load_optimization_problem(args.problem, intervals=args.intervals)
    with output_lock(out), output_set(out, force=args.force) as tmp:
        return _sensitivity_into(op, out, tmp, args)


def _sensitivity_into(op, out: Path, tmp: Path, args: argparse.Namespace) -> int:
    from .sensitivity.export import write_sensitivity
    from .sensitivity.optimal import check_by_resolves, optimal_sensitivity, sensitivity_parameters
    from .sensitivity.params import SensitivityError, resolve_parameters

    names, where = sensitivity_parameters(op, args.params)
    names = resolve_parameters(names, op.problem.model, where)  # fail fast, before the solve
    print(f"antig sensitivity: {op.problem.name}; {len(names)} parameter(s): {', '.join(names)}", flush=True)
    try:
        sens = optimal_sensitivity(op, names, verbose=args.verbose)
    except SensitivityError as exc:
        if "no optimum" in str(exc):
            print(f"antig sensitivity: {exc}", file=sys.stderr)
            return EXIT_INFEASIBLE
        raise
    tm = sens.timing
    print(f"  J* = {sens.objective:.1f} kPa^2 s; IPOPT {tm['solve_s']:.1f} s; sensitivities {tm['kkt_s']:.2f} s "
          f"({100 * tm['ratio_kkt_to_solve']:.0f} % of the solve)", flush=True)
    if args.check:
        print("  checking by warm-started re-solves (central differences, +/-10 % band)...", flush=True)
        check_by_resolves(sens)
    d = sens.kkt.diagnostics
    print(f"  active set: {d['active_constraints']} constraints, {d['active_bounds']} bounds, "
          f"{len(d['weakly_active_constraints']) + len(d['weakly_active_bounds'])} weakly active; "
          f"LICQ {d.get('licq')}; second-order sufficiency {d.get('sosc')}")
    for j, n in enumerate(sens.names):
        line = (f"  {n} = {sens.theta[j]:.6g} {sens.units[j]}: dJ/dp {sens.dJ[j]:.4g} (envelope "
                f"{sens.dJ_envelope[j]:.4g}), normalised {sens.dJ_normalised[j]:.3f}; d margin/dp "
                f"(fixed schedule) {sens.d_margin_fixed[j]:.4g} mmHg/{sens.units[j]}")
        if not sens.kkt.valid[j]:
            line += "; NO two-sided derivative: " + "; ".join(sens.kkt.reasons[j])
        if sens.check:
            c = sens.check[n]
            line += f"; FD check: dJ rel err {c['rel_err_dJ']:.1e}, du rel err {c['rel_err_du']:.1e}"
        print(line)
    files = write_sensitivity(sens, tmp, force=True)
    for p in files.values():
        print(f"  wrote {out / p.name}")
    return EXIT_OK


def _cmd_cache(args: argparse.Namespace) -> int:
    from .ocp.derivatives import cache_dir, clear_cache

    if args.action == "path":
        print(cache_dir())
        return EXIT_OK
    r = clear_cache()

    def n(k, one, many):
        return f"{r[k]} {one if r[k] == 1 else many}"

    print(f"antig cache clear: removed {n('libraries', 'library', 'libraries')}, "
          f"{n('hash_files', 'hash file', 'hash files')} and {n('build_folders', 'build folder', 'build folders')} "
          f"({r['bytes']} bytes) from {r['folder']}")
    return EXIT_OK


def _para(text: str) -> str:
    """A help description wrapped to 88 columns (the epilogs keep their own layout)."""
    return textwrap.fill(text, 88)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``antig`` command (all subcommands).

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="antig",
        description=_para((
            "antig: physics-based design of anti-G protection (suit pressure schedules "
            "that keep eye- and brain-level blood pressure above threshold under +Gz)."
        )),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"antig {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    walls = sub.add_parser(
        "walls",
        help="print the seed aorta's thick-walled tube law (pressure, distensibility, PWV)",
        description=_para((
            "Transmural pressure, area distensibility and Bramwell-Hill pulse-wave speed of "
            "the seed's ascending aorta (r = 1.47 cm, h = 0.164 cm, A = 0.8) at the given "
            "stretches, with B = 11.35e4 read as printed (dyn/cm^2) and as N/m^2."
        )),
        epilog="Examples:\n  antig walls --stretch 1.1 1.2 1.5 2.0\n  antig walls --stretch 1.45 --json\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    walls.add_argument(
        "--stretch",
        type=float,
        nargs="+",
        default=[1.1, 1.2, 1.5, 2.0],
        metavar="R1/r1",
        help="inner circumferential stretches to tabulate (default: 1.1 1.2 1.5 2.0)",
    )
    walls.add_argument("--json", action="store_true",
                       help="print the same rows as a JSON list (one object per stretch) instead of a table")
    walls.set_defaults(func=_cmd_walls)

    sim = sub.add_parser(
        "simulate",
        help="simulate a problem (G profile, suit) and write trajectory, summary and plot",
        description=_para((
            "Simulate the circulation model of PROBLEM.toml through its G profile from the "
            "computed 1-G resting state. Writes DIR/trajectory.csv (t_s, gz, then every output "
            "with its unit in the column name), DIR/summary.json (min_p_eye_mmHg, "
            "t_min_p_eye_s, max_hr_per_min, min_co_L_per_min, ...) and DIR/simulation.png."
        )),
        epilog=(
            "Examples:\n"
            "  antig simulate problems/ror-7g.toml --out out/ror-7g\n"
            "  antig simulate problems/sacm.toml --out out/sacm-nosuit --suit none\n"
            "  antig simulate problems/ror-7g.toml --out out/opt --suit out/solve/schedule.csv\n"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sim.add_argument("problem", metavar="PROBLEM.toml",
                     help="problem file (format: docs/problem-file.md), or the name of a bundled "
                     "problem such as ror-7g")
    sim.add_argument("--out", required=True, metavar="DIR",
                     help="output directory (created if missing; files in it are replaced)")
    sim.add_argument(
        "--suit", metavar="none|standard|FILE.csv", default=None,
        help="override the problem's suit: none, the standard G-valve, or a schedule CSV "
        "(t_s, suit_<bladder>_kPa columns, the format optimal schedules are exported in)",
    )
    sim.add_argument("--fidelity", choices=["beat-averaged", "pulsatile"], default=None,
                     help="override the problem's model fidelity: beat-averaged (cycle means, "
                     "fast) or pulsatile (every heart beat resolved, output step <= 5 ms)")
    sim.set_defaults(func=_cmd_simulate)

    solve = sub.add_parser(
        "solve",
        help="optimise the suit pressure schedule of a problem (least effort, pressure kept up)",
        description=_para((
            "Find the suit command schedule of PROBLEM.toml ([suit] schedule = \"optimize\", "
            "[constraint], [objective], [solver]) that keeps the constrained pressure above its "
            "threshold at least effort (Radau collocation, IPOPT), re-simulate it and compare "
            "with no suit and the standard G-valve. Writes DIR/schedule.csv, result.json, "
            "valve_table.csv, trajectory.csv, summary.json, simulate.toml and solution.png. Exit 0 "
            "optimal, 3 infeasible (smallest violation reported, files written), 2 bad input, 4 "
            "solver failure."
        )),
        epilog=(
            "Examples:\n"
            "  antig solve problems/ror-7g.toml --out out/solve\n"
            "  antig solve problems/ror-7g.toml --out out/solve --intervals 60 --force --quiet\n"
            "  antig simulate out/solve/simulate.toml --out out/check\n"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    solve.add_argument("problem", metavar="PROBLEM.toml",
                       help="optimisation problem file with [suit] schedule = \"optimize\" "
                       "(format: docs/problem-file.md), or a bundled problem name")
    solve.add_argument("--out", required=True, metavar="DIR",
                       help="output directory (created if missing; existing result files in it "
                       "are only replaced with --force)")
    solve.add_argument("--intervals", type=int, default=None, metavar="N",
                       help="collocation intervals over the run (default: the file's [solver] "
                       "intervals); fewer solve faster, more resolve the schedule finer")
    solve.add_argument("--quiet", action="store_true",
                       help="print nothing but errors (default: a progress line per IPOPT iteration)")
    solve.add_argument("--force", action="store_true",
                       help="overwrite result files already in DIR (default: refuse, before solving)")
    solve.set_defaults(func=_cmd_solve)

    sens = sub.add_parser(
        "sensitivity",
        help="post-optimal sensitivities of an optimal schedule to model parameters (A, B, ...)",
        description=_para((
            "Solve the optimisation problem of PROBLEM.toml and differentiate the optimum with "
            "respect to model parameters by the implicit function theorem on its KKT system "
            "(explicit active set, LICQ and second-order checks, envelope cross-check). Writes "
            "DIR/sensitivity.json, DIR/schedule_sensitivity.csv (t_s, d_suit_<bladder>_kPa_d_<param>) "
            "and DIR/sensitivity.png. Exit 0 ok, 2 bad input (unknown parameter: the valid names "
            "are listed), 3 no optimum."
        )),
        epilog=(
            "Examples:\n"
            "  antig sensitivity problems/ror-7g.toml --params A,B --out out/sens\n"
            "  antig sensitivity problems/ror-7g.toml --params walls.veins.B,levels.eye --out out/s2 --check\n"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sens.add_argument("problem", metavar="PROBLEM.toml",
                      help="optimisation problem file (format: docs/problem-file.md), or a bundled "
                      "problem name such as ror-7g")
    sens.add_argument("--params", default=None, metavar="A,B,...",
                      help="comma-separated parameter names; a short name (A, B, suit_transmission) stands "
                      "for every group (default: the file's [sensitivity] parameters)")
    sens.add_argument("--out", required=True, metavar="DIR", help="output directory (must be new or empty)")
    sens.add_argument("--check", action="store_true",
                      help="also check by central differences of warm-started re-solves and re-solve at +/-10 %%")
    sens.add_argument("--intervals", type=int, default=None, metavar="N",
                      help="collocation intervals over the run (default: the file's [solver] intervals)")
    sens.add_argument("--force", action="store_true", help="write into an existing non-empty DIR")
    sens.add_argument("--verbose", action="store_true",
                      help="print progress (solve, KKT checks, re-solves) and IPOPT's iteration log")
    sens.set_defaults(func=_cmd_sensitivity)

    chk = sub.add_parser(
        "check",
        help="validate a problem file (and its model) without simulating or solving",
        description=_para((
            "Read and validate a problem file, simulation or optimisation, and the model it names, "
            "exactly as simulate and solve would, and stop before any work: exit 0 with a one-line "
            "summary, or 2 with the first problem found (file, section and key)."
        )),
        epilog="Examples:\n  antig check problems/ror-7g.toml\n  antig check problems/sacm.toml --intervals 600\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    chk.add_argument("problem", metavar="PROBLEM", help="problem file (TOML) or bundled problem name")
    chk.add_argument("--intervals", type=int, default=None, metavar="N",
                     help="check this [solver] intervals override too (optimisation problems)")
    chk.set_defaults(func=_cmd_check)

    val = sub.add_parser(
        "validate",
        help="run every row of the published validation data set (validation/data.csv) and print pass/fail",
        description=_para((
            "Run every row of the validation data set (validation/data.csv, protocols in "
            "validation/protocols.toml; band rule and split in docs/calibration.md): simulate each "
            "protocol once, read out the model value and print it with the published value and band, "
            "pass / fail / not counted and calibration / held-out; then the counts per category, the "
            "calibration and held-out pass percentages (tolerance rows apart) and the symptom ladder "
            "(G at peripheral light loss, blackout, G-LOC; gradual and rapid onset, relaxed and "
            "suited). Rows whose protocol needs an input or output the model does not have yet fail "
            "with the reason. Nothing is tuned per row."
        )),
        epilog="Examples:\n  antig validate\n  antig validate --model models/my-model.toml --out out/validation\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    val.add_argument("--model", default="reference-adult", metavar="NAME|FILE.toml",
                     help="bundled model name or model file (format: docs/model-file.md; "
                     "default reference-adult)")
    val.add_argument("--fidelity", choices=["beat-averaged", "pulsatile"], default="beat-averaged",
                     help="model fidelity: beat-averaged (default, seconds) or pulsatile "
                     "(every beat resolved, minutes)")
    val.add_argument("--out", metavar="DIR", default=None,
                     help="also write DIR/validation.csv: the data-set columns plus model_value, "
                     "model_unit, result and reason (written to a temporary file, then renamed)")
    val.set_defaults(func=_cmd_validate)

    cache = sub.add_parser(
        "cache",
        help="show or empty the cache of compiled point derivatives",
        description=_para((
            "The compiled point derivatives ([solver] derivatives = \"compiled\", or \"auto\" on "
            "large grids) are cached in $ANTIG_CACHE_DIR/compiled or ~/.cache/antig/compiled, a "
            "folder of mode 0700 that antig checks before loading anything from it "
            "(docs/optimisation.md#derivatives). 'path' prints that folder; 'clear' removes antig's "
            "libraries (point_*.so), their recorded sha256 files (point_*.so.sha256) and left-over "
            "build-* folders, nothing else, and prints how many and how many bytes. Do not clear "
            "while a solve compiles."
        )),
        epilog="Examples:\n  antig cache path\n  antig cache clear\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    cache.add_argument("action", choices=["path", "clear"], metavar="path|clear",
                       help="'path': print the cache folder; 'clear': remove the compiled libraries, "
                       "their hash files and build folders")
    cache.set_defaults(func=_cmd_cache)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``antig`` command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code (also used by the console entry point).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return EXIT_BAD_INPUT  # no command is not a run
    try:
        with warnings.catch_warnings():
            # a warning is one line, like the errors
            warnings.showwarning = lambda message, category, *a, **k: print(
                f"antig {args.command}: warning: {message}", file=sys.stderr)
            code = args.func(args)
        if _SIGNALLED[0] is not None:  # a signal that a C extension swallowed
            return _signal_exit(args.command, _SIGNALLED[0])
        return code
    except OutputError as exc:
        print(f"antig {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_OUTPUT
    except OSError as exc:
        if exc.errno == errno.ENOSPC:
            print(f"antig {args.command}: error: disk full ({exc})", file=sys.stderr)
            return EXIT_OUTPUT
        print(f"antig {args.command}: error: {exc}", file=sys.stderr)  # an input file
        return EXIT_BAD_INPUT
    except (ValueError, KeyError) as exc:
        # bad input: a clear message, no traceback
        print(f"antig {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"antig {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except _Terminated:
        print(f"antig {args.command}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except Exception as exc:
        # a signal that arrives inside a C extension's call comes back wrapped (CasADi's
        # SWIG layer raises SystemError "returned a result with an exception set")
        cause = _interrupt_in(exc) or _SIGNALLED[0]
        if cause is not None:
            return _signal_exit(args.command, cause)
        # a bug: the traceback to a log file, one line to the user
        log = _crash_log()
        print(f"antig {args.command}: internal error (a bug); the traceback is in {log}", file=sys.stderr)
        return EXIT_ERROR


_Terminated = Terminated


def _signal_exit(command: str, cause) -> int:
    """The one line and the exit code of a run ended by SIGTERM (143) or SIGINT (130)."""
    print(f"antig {command}: {'terminated' if cause is _Terminated else 'interrupted'}", file=sys.stderr)
    return EXIT_TERMINATED if cause is _Terminated else EXIT_INTERRUPTED


_SIGNALLED = SIGNALLED


def _interrupt_in(exc: BaseException):
    """``_Terminated`` or ``KeyboardInterrupt`` if one is in ``exc``'s chain of causes, else None."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, _Terminated):
            return _Terminated
        if isinstance(exc, KeyboardInterrupt):
            return KeyboardInterrupt
        exc = exc.__cause__ or exc.__context__
    return None


def _crash_log() -> Path:
    """Write the current exception's traceback to a fresh log file; returns its path."""
    import tempfile
    import traceback

    fd, name = tempfile.mkstemp(prefix="antig-crash-", suffix=".log")
    with os.fdopen(fd, "w") as fh:
        fh.write(f"antig {__version__}, {' '.join(sys.argv)}\n")
        traceback.print_exc(file=fh)
    return Path(name)


def run() -> None:
    """The console entry point (``antig``, ``python -m antig``): this process is antig's own,
    so IPOPT may keep its work arrays in glibc's heap (:func:`antig.ocp.heap.own_process_heap`)."""
    from .ocp.heap import own_process_heap

    def terminated(signum, frame):
        _SIGNALLED[0] = _Terminated  # remembered: a C extension may swallow the exception
        raise _Terminated()

    def interrupted(signum, frame):
        _SIGNALLED[0] = KeyboardInterrupt
        raise KeyboardInterrupt()

    own_process_heap()
    signal.signal(signal.SIGTERM, terminated)
    signal.signal(signal.SIGINT, interrupted)
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    run()
