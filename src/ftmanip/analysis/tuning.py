"""One tuning procedure for every controller: ``studies/tuning_*.toml``, chosen here.

Each spec is an ``ftmanip sweep`` over a grid of a controller's free gains, in the parametrisation
of its design rule (a bandwidth omega for the computed-torque laws and ADRC, the exponent and gain
of (11)-(12) for the finite-time controller), and over the design set: the nominal plant and all
masses and lengths scaled by the grid factor :data:`DESIGN_FACTOR`, each with and without the
encoder (the spec's two systems).  The objective is the worst tracking error on the window over the
design set.  A candidate is admissible for a joint if, on every design point, the run ends finite
and acquires the trajectory (error below :data:`STABLE_ERROR`), the limits (7) are active on at
most :data:`SAT_SHARE` of the window's samples, and the total variation of u per second from the
switch (16) on is at most :func:`tv_bound`.  Per-joint gains are chosen per joint group
(:data:`GROUPS`), scalar gains on all joints at once: the admissible candidate of least objective,
where candidates within :data:`TIE` of it are a tie won by the gains the spec's first system ships;
with none admissible, nothing is chosen.  The procedure and its reasons: docs/robustness.md, "One
tuning procedure for every controller".
"""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

DESIGN_FACTOR = "plant scale"
STABLE_ERROR = 0.5
SAT_SHARE = 0.5
TV_HZ = 10.0
TIE = 0.05  # objectives within 5 % of the best are a tie
GROUPS = ((1,), (2, 3))


def tv_bound() -> tuple:
    """The bound on the total variation of u per second, per joint: 2 (u_upper + u_lower) TV_HZ,
    the variation of a sine over the whole range of (7) at TV_HZ Hz, with the limits of the
    corrected scenario (E3), which every controller shares."""
    from ftmanip.systems.scenarios import CORRECTED

    c = CORRECTED.controller
    return tuple(2.0 * (hi + lo) * TV_HZ for hi, lo in zip(c.u_upper, c.u_lower))


def tuned_factors(spec) -> list:
    """The spec's gain factors: every grid factor but the design set's."""
    return [f for f in spec.factors if f.kind == "grid" and f.label != DESIGN_FACTOR]


def per_joint(spec) -> bool:
    """True if every gain factor sets a vector gain on each of the three joints."""
    for f in tuned_factors(spec):
        joints = {int(m.group(1)) for v in f.variables for m in [re.search(r"\[(\d)\]$", v)] if m}
        if joints != {1, 2, 3}:
            return False
    return True


def evaluate(spec, rows: list) -> list:
    """Per candidate (a tuple of gain-factor values, grid order): its design-set figures per joint.

    Returns a list of dicts: ``values``, ``runs``, ``stable`` (bool), and per joint j (0-based
    lists) ``error`` (worst tracking_max[j]), ``sat`` (worst sat_window[j]) and ``tv`` (worst
    tv_u_per_s[j] over the bound)."""
    bound = tv_bound()
    labels = [f.label for f in tuned_factors(spec)]
    out = {}
    for r in rows:
        key = tuple(r[f"factor: {n}"] for n in labels)
        c = out.setdefault(key, {"values": key, "runs": 0, "stable": True, "error": [0.0] * 3, "sat": [0.0] * 3,
                                 "tv": [0.0] * 3})
        c["runs"] += 1
        if r.get("status") != "ok":  # diverged (non-finite) or stopped: the per-joint errors say the rest
            c["stable"] = False
        for j in range(3):
            e = r.get(f"tracking_max[{j + 1}]")
            c["error"][j] = max(c["error"][j], math.inf if e is None or not math.isfinite(e) else e)
            c["sat"][j] = max(c["sat"][j], r.get(f"sat_window[{j + 1}]") or 0.0)
            tv = r.get(f"tv_u_per_s[{j + 1}]")
            c["tv"][j] = max(c["tv"][j], math.inf if tv is None else tv / bound[j])
    order = {v: i for i, v in enumerate(itertools.product(*[f.values for f in tuned_factors(spec)]))}
    return sorted(out.values(), key=lambda c: order.get(c["values"], len(order)))


def admissible(c: dict, joints) -> bool:
    """The constraints of the module docstring on ``joints`` (1-based)."""
    return (c["stable"] and all(c["error"][j - 1] < STABLE_ERROR and c["sat"][j - 1] <= SAT_SHARE
                                and c["tv"][j - 1] <= 1.0 for j in joints))


def choose(spec, rows: list) -> dict:
    """{group (tuple of joints): the admissible candidate of least worst error on the group (ties
    to the shipped gains, module docstring), or None}."""
    groups = GROUPS if per_joint(spec) else ((1, 2, 3),)
    cands = evaluate(spec, rows)
    shipped = _shipped_values(spec)
    out = {}
    for g in groups:
        ok = [c for c in cands if admissible(c, g)]
        if not ok:
            out[g] = None
            continue
        worst = {id(c): max(c["error"][j - 1] for j in g) for c in ok}
        best = min(ok, key=lambda c: worst[id(c)])
        tied = [c for c in ok if worst[id(c)] <= (1.0 + TIE) * worst[id(best)]]
        out[g] = next((c for c in tied if shipped.get(c["values"], set()) >= set(g)), best)
    return out


def _shipped_values(spec) -> dict:
    """{candidate values: the joints on which they equal the gains the spec's first system ships}."""
    from ftmanip.analysis.sweep import samples, system_name
    from ftmanip.systems.catalogue import SYSTEMS

    system = SYSTEMS.get(system_name(spec.systems[0]))
    if system is None:
        return {}
    ctrl = system.signals.controller
    have = system.parameters()[ctrl]
    labels = [f.label for f in tuned_factors(spec)]
    out = {}
    for s in samples(spec, base={v: 1.0 for f in spec.factors for v in f.variables}):
        joints = {1, 2, 3}
        for var, value in s["set"].items():
            name = var.removeprefix(f"{ctrl}.")
            if var.startswith(f"{ctrl}.") and not math.isclose(have.get(name, math.nan), value, rel_tol=1e-12):
                m = re.search(r"\[(\d)\]$", name)
                joints -= {int(m.group(1))} if m else {1, 2, 3}
        out[tuple(s["factors"][n] for n in labels)] = joints
    return out


def gains(spec, chosen: dict) -> dict:
    """{"controller.name": value} of the choice: each joint's variables from its group's candidate
    (scalar gains from the single group), by the spec's own rule (powers, weights)."""
    from ftmanip.analysis.sweep import samples
    from ftmanip.systems.signals import SIGNALS

    out = {}
    for g, c in chosen.items():
        if c is None:
            continue
        point = dict(zip([f.label for f in tuned_factors(spec)], c["values"]))
        s = next(s for s in samples(spec, base={v: 1.0 for f in spec.factors for v in f.variables})
                 if all(s["factors"][k] == v for k, v in point.items()))
        for var, value in s["set"].items():
            m = re.search(r"\[(\d)\]$", var)
            if var.startswith(f"{SIGNALS.controller}.") and (m is None or int(m.group(1)) in g):
                out[var] = value
    return out


def _fmt(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.2e}"


def table(spec, rows: list, name: str = "") -> str:
    """Markdown: every candidate's design-set figures, the choice per group, the chosen gains."""
    labels = [f.label for f in tuned_factors(spec)]
    chosen = choose(spec, rows)
    lines = [f"| {' | '.join(labels)} | runs | worst error j1 / j2 / j3 | limit active, share j1 / j2 / j3 "
             f"| TV of u / bound j1 / j2 / j3 | admissible for |", "|" + "---|" * (len(labels) + 5)]
    for c in evaluate(spec, rows):
        ok = [" ".join(map(str, g)) for g in chosen if admissible(c, g)]
        mark = [" ".join(map(str, g)) for g, w in chosen.items() if w is c]
        lines.append(f"| {' | '.join(f'{v:g}' for v in c['values'])} | {c['runs']} | "
                     f"{' / '.join(_fmt(e) for e in c['error'])} | {' / '.join(f'{v:.2f}' for v in c['sat'])} | "
                     f"{' / '.join(f'{v:.2f}' for v in c['tv'])} | "
                     f"{', '.join('joints ' + g for g in ok) or 'none'}"
                     f"{' (**chosen for joints ' + ', '.join(mark) + '**)' if mark else ''} |")
    lines.append("")
    for g, c in chosen.items():
        what = "joints " + " and ".join(map(str, g))
        if c is None:
            lines.append(f"- {what}: no admissible candidate")
        else:
            lines.append(f"- {what}: {', '.join(f'{n} = {v:g}' for n, v in zip(labels, c['values']))}, worst "
                         f"error {max(c['error'][j - 1] for j in g):.2e} on the design set")
    g = gains(spec, chosen)
    if g:
        lines += ["", "Chosen gains: " + ", ".join(f"`{k.removeprefix('controller.')} = {v:g}`" for k, v in g.items())
                  + "."]
    return "\n".join(lines)


def check_shipped(spec, rows: list) -> str:
    """A sentence naming the spec's systems, which ship the choice; ValueError naming the gain if
    one of them ships another value (the SSPs are generated from ftmanip.systems.catalogue)."""
    from ftmanip.analysis.sweep import system_name
    from ftmanip.systems.catalogue import SYSTEMS

    want = gains(spec, choose(spec, rows))
    if not want:
        return "Nothing is chosen, so the shipped gains stay as they are."
    names = [system_name(p) for p in spec.systems]
    for name in names:
        if name not in SYSTEMS:
            raise ValueError(f"{name}: not a system of ftmanip.systems.catalogue")
        ctrl = SYSTEMS[name].signals.controller
        have = SYSTEMS[name].parameters()[ctrl]
        for var, value in want.items():
            v = var.removeprefix(f"{ctrl}.")
            if not math.isclose(have[v], value, rel_tol=1e-12):
                raise ValueError(f"{name} ships {ctrl}.{v} = {have[v]!r}, the tuning chose {value!r}: update the "
                                 "defaults of the law (or ftmanip.systems.catalogue) and rebuild")
    return f"{' and '.join(f'`ssp/{n}.ssp`' for n in names)} ship these gains (checked when this block is generated)."


def markdown(spec_path, results=None, workers: int = 2, check: bool = False) -> str:
    """Run (or resume) the tuning sweep of ``spec_path`` and return its choice for the docs;
    ``check``: write nothing (``ftmanip docs --check``), the sweep resumed from a copy of the
    table in ``results``."""
    import shutil
    import tempfile

    from ftmanip.core import layout
    from ftmanip.build.project import build_all
    from ftmanip.analysis.sweep import load_spec, samples, sweep

    spec_path = Path(spec_path)
    root = layout.root()
    spec = load_spec(spec_path)
    results = Path(results) if results is not None else root / "results"
    kept = results / f"{spec_path.stem}.parquet"
    list(build_all())
    with tempfile.TemporaryDirectory(prefix="ftmanip-docs-check-") as scratch:
        if check:
            output = Path(scratch) / kept.name
            if kept.is_file():
                shutil.copyfile(kept, output)
        else:
            results.mkdir(parents=True, exist_ok=True)
            output = kept
        rows = sweep(spec, output, workers=workers, progress=False)
    n = len(samples(spec)) * len(spec.systems)  # the runs' cost is machine-dependent: not in the docs
    try:
        rel = spec_path.resolve().relative_to(root).as_posix()
    except ValueError:
        rel = spec_path.name
    bound = ", ".join(f"{b:.0f}" for b in tv_bound())
    head = (f"`ftmanip sweep {rel} --output results/{spec_path.stem}.parquet --workers 2` ({n} runs; "
            f"constraints: stable with error < {STABLE_ERROR:g}, "
            f"limit active <= {100 * SAT_SHARE:g} % of the window, TV of u per second <= that of a full-range "
            f"{TV_HZ:g} Hz sine = {bound} N/s, N.m/s, N.m/s)")
    return "\n\n".join([head, table(spec, rows), check_shipped(spec, rows)])
