"""Command-line interface: a small layer over the library.  Errors print one line and exit
non-zero; no tracebacks."""

from __future__ import annotations

import sys

if "__mp_main__" in sys.modules:
    # a process that multiprocessing's spawn starts (a local sweep worker) imports the CLI as its
    # parent's main module, before anything else: the terminal's Ctrl-C reaches the whole process
    # group, but stopping is the sweep's, in the parent
    import signal

    for _s in (signal.SIGINT, signal.SIGHUP):
        signal.signal(_s, signal.SIG_IGN)

import argparse
import math
import warnings
from pathlib import Path

from ftmanip.cli.errors import CliError
from ftmanip.cli.output import check_outputs, print_summary, stopped, write_results
from ftmanip.cli import tls
from ftmanip.core.extras import require

EXAMPLES = {
    "in-process": "ftmanip in-process --system corrected --output results/in-process.csv",
    "plot": "ftmanip plot results/in-process.csv --output results/figures",
    "study": "ftmanip study ablation",
    "build": "ftmanip build",
    "docs": "ftmanip docs --check --fast\n  ftmanip docs --only 'study tswitch'",
    "run": "ftmanip run --output results/corrected.csv --plot results/figures\n"
           "  ftmanip run --replace controller=My.fmu --set plant.m1=1.2 --output results/mine.csv",
    "validate": "ftmanip validate fmus/Manipulator3DOF.fmu ssp/Manipulator_corrected.ssp",
    "sweep": "ftmanip sweep studies/mismatch.toml --output results/mismatch.parquet --workers 2",
    "export-cross-check": "ftmanip export-cross-check ../fmi-cross-check",
    "export": "ftmanip export ~/ftmanip-fmus",
}


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line (``ftmanip run: argument --step: ...``), exit 2; ``--help`` shows
    the usage."""

    def error(self, message):
        self.exit(2, f"{self.prog}: {_one_line(message)} (see {self.prog} --help)\n")


def _sub(subs, name, help_, description, aliases=()):
    return subs.add_parser(name, help=help_, description=description, aliases=list(aliases),
                           epilog=f"example:\n  {EXAMPLES[name]}",
                           formatter_class=argparse.RawDescriptionHelpFormatter)


def _positive_float(text):
    from ftmanip.core.validation import number, quoted

    try:
        v = number(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if not math.isfinite(v) or not v > 0:
        raise argparse.ArgumentTypeError(f"{quoted(text)} is out of range: must be finite and > 0")
    return v


def _count(text):
    """A whole number >= 1 (``--workers``, ``--samples``), strictly written."""
    from ftmanip.core.validation import quoted

    if not isinstance(text, str) or not text.isascii() or not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{quoted(text)} is out of range: must be a whole number >= 1")
    return int(text)


def _run_options(p, defaults_from: str, output: str):
    """Options shared by ``reference`` and ``run``."""
    p.add_argument("--stop-time", type=_positive_float, help=f"simulated time in s (default: {defaults_from})")
    p.add_argument("--step", type=_positive_float, help=f"communication/sample step h in s (default: {defaults_from})")
    p.add_argument("--output-interval", type=_positive_float,
                   help="recording interval in s, a multiple of the step (default 1e-3, or the step if longer)")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                   help="gauss-seidel (default): u(t_k) from x(t_k); jacobi: the command one step late")
    p.add_argument("--output", default=output,
                   help=f"CSV file to write (default {output}); replaced atomically when the run completes, "
                        "a run stopped by a signal writes <name>.partial.csv instead")
    p.add_argument("--plot", metavar="DIR", help="also draw the figures into DIR")


def parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="ftmanip",
        description="Finite-time trajectory tracking of a 3-DOF P-R-R manipulator (Chen et al., IEEE Access "
                    "2018) as FMI 2.0 co-simulation FMUs, an SSP system and a master algorithm.",
        epilog="examples:\n  " + "\n  ".join(EXAMPLES.values()),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=version_text(),
                   help="the package version, the FMI version, the pythonfmu version and the native contract")
    subs = p.add_subparsers(dest="command", metavar="COMMAND")

    r = _sub(subs, "in-process", "run a system in one process (no FMI)",
             "Run a system in one process, its models stepped as the master steps the FMUs: the plant "
             "integrated over each step with the command held, the controller updated once per step. Writes "
             "a CSV with the co-simulation's column names. Also called as ftmanip reference.",
             aliases=("reference",))
    r.add_argument("--system", default="corrected",
                   help="a system of ftmanip.systems.catalogue by name, with or without its Manipulator_ prefix "
                        "(default: corrected); an unknown name is refused with the list of all")
    r.add_argument("--scenario", dest="system", help=argparse.SUPPRESS)  # the option's former name
    _run_options(r, "the system's", "results/in-process.csv")

    pl = _sub(subs, "plot", "draw the paper-like figures from a results CSV",
              "Draw Fig. 3 (v_hat vs v), Fig. 4 (taud_hat vs tau_d), Fig. 5 (x vs x_d), the tracking error "
              "on a log scale and the commands u from a results CSV.")
    pl.add_argument("csv", help="a results CSV, or a sweep's .parquet table (error distribution, success map)")
    pl.add_argument("--output", default="results/figures", help="directory for the PNG files")

    st = _sub(subs, "study", "run a study of docs/paper-reproduction.md and print its table",
              "Run one study and print a Markdown table: convergence (Ta, Tc, Ttol of both scenarios), "
              "step (error versus step), rate (what the sampled-data discretisation S1 gives at 1 and 10 kHz), "
              "ablation (each correction undone), joint1 (E3 limits), energy (E1: energy drift in free motion), "
              "jacobi (robustness to a one-step command delay), controllers (finite-time against computed "
              "torque, nominal and under mismatch, friction, an encoder), tswitch (the switch time of (16)), "
              "hold (the start-up hold c_tau), divergence (what the printed configuration's overflow depends "
              "on), bounds (lambda_max(M^-1), beta0/beta1 against the disturbance, the bound (15)), sliding "
              "(when s and w are zero; the sliding-mode gains), transient (the start-up peaks).  "
              "ftmanip docs puts every table in its place in the docs.")
    from ftmanip.analysis.studies import STUDIES

    st.add_argument("name", choices=STUDIES)

    d = _sub(subs, "docs", "regenerate every generated table and figure of the docs and the README",
             "Regenerate the generated blocks (<!-- ftmanip docs: NAME --> ... <!-- end -->) of README.md and "
             "docs/*.md, and the report's figures; with --check, write nothing and list the stale blocks "
             "(exit 1 if any).  ftmanip.analysis.report.")
    d.add_argument("--check", action="store_true", help="compare instead of writing; exit 1 if a block is stale")
    d.add_argument("--fast", action="store_true", help="only the blocks that take under a minute")
    d.add_argument("--only", action="append", metavar="NAME", help="only this block (repeatable), e.g. 'study hold'")
    d.add_argument("--no-figures", dest="figures", action="store_false", help="tables only")

    b = _sub(subs, "build", "build the FMUs and the SSPs",
             "Build fmus/*.fmu from the sources under fmus/ and pack ssp/*.ssp; skips what is up to date.")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")

    ru = _sub(subs, "run", "co-simulate an SSP with the ftmanip master",
              "Co-simulate an SSP (default: the corrected scenario, built if missing) with the ftmanip master "
              "algorithm and write the results as CSV.")
    ru.add_argument("ssp", nargs="?", help="the .ssp file (default: ssp/Manipulator_corrected.ssp)")
    _run_options(ru, "the SSP's", "results/corrected.csv")
    ru.add_argument("--replace", action="append", default=[], metavar="COMPONENT=FMU",
                    help="run COMPONENT with another FMU (connections kept by connector name); repeatable")
    ru.add_argument("--set", action="append", default=[], metavar="COMPONENT.VARIABLE=VALUE",
                    help="override a parameter or an input's start value, after the SSP's bindings; repeatable")
    ru.add_argument("--set-file", action="append", default=[], metavar="SSV",
                    help="an SSV whose parameters (named component.variable) override the SSP's; repeatable")
    ru.add_argument("--no-feedthrough", action="append", default=[], metavar="COMPONENT",
                    help="declare that COMPONENT's outputs do not depend directly on its inputs (for FMUs that "
                         "declare no dependencies); repeatable")
    ru.add_argument("--describe", action="store_true",
                    help="print the system (components, connections, parameters and where each value comes from) "
                         "and exit")

    sw = _sub(subs, "sweep", "run many co-simulations of an SSP on a Dask cluster (robustness studies)",
              "Run the samples of a sweep spec (TOML: the SSP, factors over any parameter, the metrics window), "
              "each a full co-simulation by the ftmanip master, on a local Dask cluster (one worker process per "
              "core) or an existing scheduler; one row per sample in Parquet.  Rerunning with the same output "
              "skips the finished samples; Ctrl-C keeps them.  The spec format: ftmanip.analysis.sweep.")
    sw.add_argument("spec", help="the sweep spec (.toml)")
    sw.add_argument("--output", required=True, help="Parquet file of the results (one row per sample)")
    sw.add_argument("--workers", type=_count, help="local worker processes (default: one per core)")
    sw.add_argument("--scheduler", metavar="ADDRESS",
                    help="an existing Dask scheduler, e.g. tls://host:8786; it and its workers can run code in "
                         "this process: trusted clusters only (default: a local cluster only this user can reach)")
    sw.add_argument("--tls-ca-file", metavar="PEM", help="--scheduler's CA certificate (TLS clusters; default: "
                                                         "Dask's configuration, distributed.comm.tls)")
    sw.add_argument("--tls-cert", metavar="PEM", help="this client's certificate for --scheduler")
    sw.add_argument("--tls-key", metavar="PEM", help="this client's private key for --scheduler (default: in --tls-cert)")
    sw.add_argument("--samples", type=_count, help="random draws per grid point (overrides the spec)")
    sw.add_argument("--stop-time", type=_positive_float, help="simulated time of each sample (overrides the spec)")
    sw.add_argument("--csv", action="store_true", help="also write the table as CSV beside the Parquet file")

    v = _sub(subs, "validate", "validate FMUs and SSPs",
             "Check FMUs (fmpy validate, fmutool -check, ftmanip's own checks) and SSPs (XSD schemas, "
             "references); prints one line per finding.")
    v.add_argument("files", nargs="*", help="default: every fmus/*.fmu and ssp/*.ssp")

    x = _sub(subs, "export-cross-check", "write the FMUs in the FMI Cross-Check layout",
             "Write every FMU with its _ref.opt, _in.csv (inputs recorded from the closed loops), _ref.csv "
             "(the FMU simulated by fmpy with that input) and ReadMe.txt to "
             "DIR/fmus/2.0/cs/linux64/ftmanip/<version>/<Model>/, as the FMI Cross-Check rules want and "
             "fmpy's validate_test_fmu checks.  Builds stale FMUs first.  An existing ftmanip/<version> folder "
             "is replaced only by a complete new one; nothing else under DIR is touched.")
    x.add_argument("dir", metavar="DIR", help="the cross-check repository (or any folder; created if missing)")

    e = _sub(subs, "export", "write the FMUs and SSPs, ready for other tools, into a folder",
             "Build what is stale, then write every FMU (DIR/<Model>.fmu), every SSP system (DIR/<System>.ssp) "
             "and a README.md of what each is into DIR (created if missing).  Each file is replaced atomically; "
             "other files in DIR are left alone.")
    e.add_argument("dir", metavar="DIR", help="the folder to write into")
    return p


def version_text() -> str:
    """``ftmanip --version``: what a bug report needs."""
    from importlib.metadata import PackageNotFoundError, version

    from ftmanip import __version__
    from ftmanip.native import libraries as native
    from ftmanip.fmi.handover import NATIVE_CONTRACT

    try:
        pythonfmu = version("pythonfmu")
    except PackageNotFoundError:
        pythonfmu = "not installed"
    built = native.contract(native.SHIM)
    libs = (f"native libraries built with contract {built}" if built is not None
            else "native libraries not built")
    from ftmanip.fmi.fmi3 import FMI3_CONTRACT

    built3 = native.contract(native.FMI3_FRONT)
    front3 = f"built with {built3}" if built3 is not None else "not built"
    return (f"ftmanip {__version__} (FMI 2.0 co-simulation; pythonfmu {pythonfmu}; "
            f"native contract {NATIVE_CONTRACT}, {libs}; FMI 3.0 editions: front-end contract {FMI3_CONTRACT}, "
            f"{front3})")


def cmd_in_process(a):
    from ftmanip.systems import catalogue as systems, inprocess

    sc = systems.get(a.system)
    check_outputs(a)
    try:
        result = inprocess.simulate(sc, a.stop_time, a.step, a.output_interval, progress=True, algorithm=a.algorithm)
    except inprocess.Diverged as exc:
        write_results(exc.result, a.output, a.plot)
        raise CliError(str(exc)) from None
    write_results(result, a.output, a.plot)
    print_summary(result)


def cmd_plot(a):
    require("plot", *(("sweep",) if a.csv.endswith(".parquet") else ()))
    from ftmanip.analysis.plot import plot_results, plot_sweep

    if not Path(a.csv).is_file():
        raise CliError(f"{a.csv}: no such file")
    figures = plot_sweep(a.csv, a.output) if a.csv.endswith(".parquet") else plot_results(a.csv, a.output)
    for f in figures:
        print(f"wrote {f}")


def cmd_study(a):
    from ftmanip.analysis.studies import markdown

    print(markdown(a.name))


def cmd_docs(a):
    from ftmanip.core.layout import root as checkout
    from ftmanip.analysis.report import figures, regenerate

    root = checkout()
    if not (root / "docs").is_dir():
        raise CliError(f"{root} has no docs/ folder: ftmanip docs regenerates the documents of a checkout "
                       "(run it from the repository root)")
    require("plot", "sweep")
    findings = regenerate(root, only=a.only, fast=a.fast, check=a.check, log=lambda m: print(m, file=sys.stderr))
    if a.check:
        for f in findings:
            print(f)
        if findings:
            raise CliError(f"{len(findings)} generated block(s) stale: run ftmanip docs")
    elif a.figures and not a.only:
        figures(root, log=lambda m: print(m, file=sys.stderr))


def cmd_build(a):
    from ftmanip.build.project import build_all

    for path, built in build_all(force=a.force):
        print(f"{'built' if built else 'up to date'}: {path}")


def _changes(a):
    """--replace, --set, --set-file and --no-feedthrough as the keyword arguments of simulate()."""
    from ftmanip.master import SystemError_, parse_set, read_set_file
    from ftmanip.core.validation import quoted

    replace = {}
    for text in a.replace:
        name, sep, path = text.partition("=")
        if not sep or not name or not path:
            raise CliError(f"--replace {quoted(text)}: expected COMPONENT=PATH.fmu, e.g. controller=My.fmu")
        if name in replace:
            raise CliError(f"--replace {quoted(name, plain=True)}: given twice")
        replace[name] = Path(path)
    try:
        overrides = [o for f in a.set_file for o in read_set_file(f)] + [parse_set(t) for t in a.set]
    except SystemError_ as exc:
        raise CliError(str(exc)) from None
    return {"replace": replace, "overrides": overrides, "no_feedthrough": list(a.no_feedthrough)}


def cmd_run(a):
    import signal

    from ftmanip import __version__
    from ftmanip.build.project import build_all
    from ftmanip.core.interrupt import Deferred, Interrupted, exit_code, name as signal_name
    from ftmanip.master import RunStopped, SystemError_, default_ssp, describe, simulate

    ssp = None if a.ssp is None else Path(a.ssp)
    changes = _changes(a)
    out = None if a.describe else check_outputs(a, inputs=[ssp or default_ssp(), *changes["replace"].values(),
                                                      *a.set_file], sidecar=True)
    if ssp is None:
        for path, built in build_all():
            if built:
                print(f"built {path}")
        ssp = default_ssp()
    if a.describe:
        try:
            print(describe(ssp, **changes))
        except SystemError_ as exc:
            raise CliError(str(exc)) from None
        return
    record = {}  # filled by simulate with what ran
    meta = {"ftmanip": __version__, "command": "ftmanip run",
            "overrides": [f"{o} ({o.origin})" for o in changes["overrides"]], "no_feedthrough": changes["no_feedthrough"]}
    try:
        result = simulate(ssp, a.stop_time, a.step, a.output_interval, a.algorithm, progress=True,
                          provenance=record, **changes)
    except SystemError_ as exc:
        raise CliError(str(exc)) from None
    except RunStopped as exc:
        record["stopped"] = str(exc)
        if exc.signum is None:  # an FMU error: the run's outcome, written where asked
            if exc.result is not None and len(exc.result):
                write_results(exc.result, out, None, {**meta, **record})
            raise CliError(str(exc)) from None
        stopped(exc.result, out, {**meta, **record}, str(exc), exc.signum)
    with Deferred() as late:  # a signal while the results are written: they go to the .partial file
        try:
            write_results(result, out, a.plot, {**meta, **record}, commit=late.raise_pending)
        except (KeyboardInterrupt, Interrupted):
            record["stopped"] = f"interrupted by {signal_name(late.signum or signal.SIGINT)} while writing the results"
            stopped(result, out, {**meta, **record}, record["stopped"], late.signum or signal.SIGINT)
        if late.signum is not None:  # after the results were in place: they are complete
            raise CliError(f"interrupted by {signal_name(late.signum)} after {out} was written",
                           exit_code(late.signum))
    from ftmanip.systems.signals import SIGNALS as S

    if all(S.has(result, v) for v in (S.x, S.v, S.xd, S.v_hat)):
        print_summary(result)  # the manipulator's signals are there (not when a component is swapped for another)


def cmd_sweep(a):
    require("sweep")
    import os

    from ftmanip.analysis import sweep
    from ftmanip.build.project import build_all

    try:
        spec = sweep.load_spec(a.spec, samples=a.samples, stop_time=a.stop_time)
    except sweep.SpecError as exc:
        raise CliError(str(exc), 2) from None
    security = tls.security(a)
    cpus = os.cpu_count() or 1
    if a.workers is not None and a.workers > cpus and a.scheduler is None:
        warnings.warn(f"--workers {a.workers} is more than the {cpus} CPU(s) here: each worker is a process of "
                      "its own (memory) and they share the cores (no speed-up)", RuntimeWarning, stacklevel=1)
    sweep.check_outputs(spec, a.output, a.csv)
    for path, built in build_all():
        if built:
            print(f"built {path}")
    try:
        rows = sweep.sweep(spec, a.output, workers=a.workers, scheduler=a.scheduler, csv=a.csv, security=security)
    except sweep.SpecError as exc:
        raise CliError(str(exc), 2) from None
    ok = [r for r in rows if r.get("status") == "ok"]
    good = sum(bool(r.get("success")) for r in ok)
    print(f"wrote {a.output} ({len(rows)} samples: {len(ok)} ran, {len(rows) - len(ok)} failed; "
          f"{good} within the tolerance {spec.tolerance:g})")
    if len(spec.systems) == 1:
        print(sweep.summary(rows, spec.tolerance))
    else:
        for p in spec.systems:
            name = sweep.system_name(p)
            print(f"\n{name}:\n" + sweep.summary([r for r in rows if r.get("system") == name], spec.tolerance))


def cmd_validate(a):
    require("validate")
    from ftmanip.build.project import validate_paths

    findings = validate_paths(a.files)
    for f in findings:
        print(f)
    if findings:
        raise SystemExit(1)
    print("no problems found")


def cmd_export_cross_check(a):
    from ftmanip.build.crosscheck import export

    def done(name, folder):
        sizes = ", ".join(f"{f.name} {f.stat().st_size / 1e3:.1f} kB" for f in sorted(folder.iterdir()))
        print(f"{name}: {sizes}")

    from ftmanip.native import libraries as native
    from ftmanip.build.crosscheck import FMI3_VERSION, tool_dir

    dest = export(a.dir, progress=done)
    print(f"wrote {dest} (every model folder passes fmpy's validate_test_fmu)")
    if native.supported():
        print(f"wrote {tool_dir(a.dir, fmi_version=FMI3_VERSION)} (the FMI 3.0 editions, the same experiments; "
              "every model folder passes fmpy's validate_test_fmu)")


def cmd_export(a):
    from ftmanip.build.export import export

    written = export(a.dir, progress=lambda path: print(f"wrote {path}"))
    print(f"exported {len(written) - 1} FMUs and SSPs into {a.dir} (README.md says what each is)")


def _one_line(exc) -> str:
    """The message on one line, at most about 1000 characters (a path or value from outside in it
    is cut: ftmanip.core.validation.quoted)."""
    from ftmanip.core.validation import quoted

    text = " ".join(str(exc).split())
    return text if len(text) <= 1000 else quoted(text, 1000)


COMMANDS = {"in-process": cmd_in_process, "reference": cmd_in_process, "plot": cmd_plot, "study": cmd_study, "build": cmd_build,
            "docs": cmd_docs, "run": cmd_run, "validate": cmd_validate, "sweep": cmd_sweep,
            "export-cross-check": cmd_export_cross_check, "export": cmd_export}


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    print(f"ftmanip: warning: {_one_line(message)}", file=sys.stderr if file is None else file)


def main(argv=None):
    """The command line; returns the exit code.  A stop signal at any moment, from the imports on,
    ends it with one line and 128 + the signal's number (ftmanip.core.interrupt)."""
    from ftmanip.core.interrupt import Interrupted, Raising

    show = warnings.showwarning
    command = "ftmanip"
    try:
        with Raising():  # SIGTERM, SIGHUP: unwind like Ctrl-C, so temporary files and folders go
            p = parser()  # imports numpy and the studies: a signal may come now
            a = p.parse_args(argv)
            if not a.command:
                p.print_help()
                return 2
            command = f"ftmanip {a.command}"
            warnings.showwarning = _one_line_warning
            COMMANDS[a.command](a)
    except KeyboardInterrupt:
        print(f"{command}: interrupted by SIGINT", file=sys.stderr)
        return 130
    except Interrupted as exc:
        print(f"{command}: {exc}", file=sys.stderr)
        return exc.exit_code
    except CliError as exc:
        print(f"{command}: {_one_line(exc)}", file=sys.stderr)
        return exc.code
    except (ValueError, OSError) as exc:
        print(f"{command}: {_one_line(exc)}", file=sys.stderr)
        return 1
    finally:
        warnings.showwarning = show
    return 0


if __name__ == "__main__":
    sys.exit(main())
