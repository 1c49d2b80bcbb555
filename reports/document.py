"""The report as one list of blocks (:mod:`reports.blocks`), built once from the data model.

Order: the title and the paper checked; the verdict (:mod:`reports.verdict`, stored in the
model); what the statuses mean; the paper's statements, checked; the recommended tuning;
each check; the simulations; the figures; the notes and the budgets of the run. Both
renderers draw this list, so the Markdown and the HTML hold the same items.
"""

from __future__ import annotations

from certify.core.table import SHOWN
from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.specification import Constant

from .blocks import Block, Bullets, Heading, Image, Paragraph, Table
from .decay import decay_lines
from .model import Report
from .text import gains as fmt_gains
from .text import number, point, yes_no
from .tuning_section import tuning_blocks
from .verdict import controller_name, lyapunov_name

__all__ = [
    "document",
    "check_blocks",
    "summary_rows",
    "claim_rows",
    "claim_sign",
    "value_status",
    "lyapunov_lines",
    "LOOP_NAMES",
    "STATUS_LEGEND",
]

GROUP_NAMES = {
    "H1": "H1",
    "theorem1": "Theorem 1",
    "theorem2": "Theorem 2",
    "theorem3": "Theorem 3",
    "prop1": "Proposition 1",
}

LOOP_NAMES = {
    "pure": "pure chain, u = u0",
    "host": "HOST, pure chain",
    "prop1": "HOST, perturbed chain (Proposition 1's loop)",
    "theorem2": "Theorem 2's loop (gamma = gamma_m)",
    "theorem3": "Theorem 3's loop (resets)",
}

STATUS_LEGEND = (
    ("certified", "proved for every point of the sphere by interval branch-and-bound with outward rounding"),
    ("sampled", "an extremum over finitely many sphere points: an optimistic estimate, not a proof"),
    ("refuted", "a point where the claim fails, proved in interval arithmetic or confirmed in 50 digits"),
    ("uncertified", "the proof ran out of its budget; neither proved nor refuted"),
    ("not_applicable", "a hypothesis it needs failed"),
    ("simulated", "what closed-loop simulations show: evidence, not proof"),
)


def value_status(group: dict, key: str) -> str:
    """The status of the value shown for ``key``, as the check's record carries it (its ``statuses``:
    :meth:`certify.core.results.Values.value_status`; a sampled ``delta0`` in a certified Theorem 3, a certified
    flow margin in a refuted one)."""
    return group["statuses"][key]


def summary_rows(check: dict) -> list[tuple[str, str, str, str, str]]:
    """``(constant, status, value, sampled, certified)`` for one check (the status of the value shown:
    :func:`value_status`)."""
    rows = []
    for c in SHOWN:
        g = c.record(check)
        rows.append(
            (
                c.label,
                value_status(g, c.key),
                number(g.get(c.key)),
                number(g.get(f"{c.key}_sampled")),
                number(g.get(f"{c.key}_certified")),
            )
        )
    return rows


def claim_sign(name: str) -> str:
    """How the claim ``name = value`` reads: its constant's specification's sign (a minimum is claimed ``>=``, a
    maximum ``<=``, as :func:`certify.rigorous.claims.decide` decides it); ``A`` is chosen, no specification: ``=``."""
    return "=" if name == "A" else SPECIFICATIONS[Constant(name)].claim_sign


def claim_rows(check: dict) -> list[tuple[str, str, str, str, str]]:
    """``(claim, status, certified bound, value at the refuting point, why)`` for each ``--claim`` of a check: its
    own verdict, apart from that of the hypothesis or theorem it is about (docs/theory.md §6.2)."""
    return [
        (
            f"{c['name']} {claim_sign(c['name'])} {number(c['value'])}",
            c["status"],
            number(c.get("bound")),
            number(c.get("point_value")),
            f"{c['statement']}: {c['reason']}" if c.get("reason") else c["statement"],
        )
        for c in check.get("claims") or ()
    ]


def lyapunov_lines(check: dict) -> list[str]:
    """Which ``V1`` a check used; for a synthesised one its LP record and its nonzero ``theta``."""
    syn = check.get("synthesis")
    if check["input"].get("lyapunov", "hong") == "hong" or syn is None:
        if check["input"]["controller"] == "hong":
            return ["Lyapunov function: Hong's V1 (docs/theory.md §1.1)."]
        return [f"Lyapunov function: the V1 of {controller_name(check['input']['controller'])} (docs/theory.md §1.2)."]
    if syn.get("constraints") == 0 and syn.get("rounds") == 0 and syn.get("theta") is not None:  # given, no LP
        lines = [f"Lyapunov function: synthesised V = F + W_r, V1 = V^lam / lam (docs/theory.md §2); {syn['message']}."]
        terms = [f"{t:+.6g} {n}" for n, t in zip(syn["names"], syn["theta"]) if t != 0]
        return lines + ["F = " + " ".join(terms) if terms else "F = 0"]
    lines = [
        f"Lyapunov function: synthesised V (family {syn.get('family', 'energies')}), V1 = V^lam / lam "
        f"(docs/theory.md §1.3); synthesis {syn['status']} (sampled): {_rate(syn)}{syn['constraints']} LP "
        f"constraints x "
        f"{syn['coefficients']} coefficients, {syn['rounds']} cutting-plane rounds, {syn['validated']} fresh "
        f"samples checked with {syn['violations']} violations, {syn['seconds']:.1f} s "
        f"({syn['lp_seconds']:.1f} s in the LP)."
    ]
    if syn.get("theta") is not None:
        terms = [f"{t:+.6g} {n}" for n, t in zip(syn["names"], syn["theta"]) if t != 0]
        lines.append("F = " + " ".join(terms) if terms else "F = 0")
    if syn.get("message"):
        lines.append(syn["message"] + ".")
    if syn.get("search"):
        lines.append("Families tried: " + "; ".join(_attempt(a) for a in syn["search"]) + ".")
    return lines


def _attempt(a: dict) -> str:
    """One family of a search (:func:`certify.pipeline.family_attempt`): the LP's verdict, then H1's."""
    head = f"{a['family']} ({a['coefficients']} coefficients): synthesis {a['synthesis']}"
    if a.get("farkas_bound") is not None:
        return f"{head}, exact Farkas bound {number(a['farkas_bound'])} (no member of the family)"
    text = f"{head}, H1 {a['H1']}"
    if a.get("c_certified") is not None:
        text += f", c >= {number(a['c_certified'])}"
    prover = a.get("prover")
    if prover is not None and a["H1"] != "certified":
        text += f", prover's last bound {number(prover['bound'])} ({prover['statement']})"
        if prover.get("point") is not None:
            text += f" at z = {point(prover['point'])}"
    return text


def _rate(syn: dict) -> str:
    """The LP's decay rate (``Vdot <= -rate V`` at its points) once a ``V`` is found, else its margin."""
    if syn.get("rate") is not None:
        return f"decay rate {number(syn['rate'])} (Vdot <= -rate V at the LP's points), "
    return f"margin eta = {number(syn['eta'])}, "


def check_title(check: dict) -> str:
    i = check["input"]
    role = f"{check['role'][0].upper()}{check['role'][1:]}: " if check.get("role") else ""
    return (
        f"{role}{controller_name(i['controller'])}, r = {i['order']}, l = {fmt_gains(i['gains'])}, "
        f"kP = {number(i['kP'])}, kI = {number(i['kI'])}, {lyapunov_name(check)}"
    )


def check_blocks(check: dict) -> list[Block]:
    i = check["input"]
    stage = "and the rigorous stage" if check.get("rigorous") else "only (no rigorous stage)"
    out: list[Block] = [
        Heading(3, check_title(check)),
        Paragraph(f"{i['samples']} sphere samples {stage}. " + " ".join(lyapunov_lines(check))),
    ]
    rows = summary_rows(check)
    shown = [r for r in rows if r[1] != "not_applicable"]
    if shown:
        out.append(Table(("constant", "status", "value", "sampled", "certified"), tuple(shown), status=(1,)))
    claims = claim_rows(check)
    if claims:
        out.append(
            Paragraph("The claims given to the check, each with its own verdict (the table above is the check's):")
        )
        out.append(
            Table(
                ("claim", "status", "certified bound", "at the refuting point", "statement"), tuple(claims), status=(1,)
            )
        )
    skipped: dict[str, list[str]] = {}
    for c, row in zip(SHOWN, rows):
        if row[1] == "not_applicable":
            skipped.setdefault(c.record(check).get("reason") or "a hypothesis it needs failed", []).append(c.label)
    for reason, labels in skipped.items():
        out.append(Paragraph(f"not_applicable ({reason}): {', '.join(labels)}."))
    ce = check["hypotheses"]["H1"].get("counterexample")
    if ce:
        out.append(
            Paragraph(
                f"H1 counterexample at z = {point(ce['point'])}: V1dot / V1^(1/2) = {ce['value_high_precision']} "
                "(50 digits)."
            )
        )
    reasons = [("H1", check["hypotheses"]["H1"].get("reason"))]
    reasons += [(g, check[g].get("reason")) for g in ("theorem1", "theorem2", "theorem3", "prop1")]
    reasons = [(GROUP_NAMES[g], r) for g, r in reasons if r and r not in skipped]
    if reasons:
        out.append(Bullets(tuple(reasons)))
    sweep = decay_lines(check)
    if sweep:
        out.append(Paragraph(" ".join(sweep)))
    out += _proofs(check)
    return out


def _proofs(check: dict) -> list[Block]:
    rig = check.get("rigorous")
    if not rig:
        return []
    proofs = [check["hypotheses"][h] for h in ("H1", "H2", "H3")] + [check[g] for g in ("theorem1", "theorem2")]
    proofs += [check["theorem3"], check["prop1"]]
    rows = tuple(
        (
            p["constant"],
            p["statement"],
            p["outcome"],
            number(p["bound"]),
            number(p["best"]),
            "-" if p["gap"] is None else f"{number(100 * p['gap'], 3)}%",
            str(p["boxes"]),
            f"{p['seconds']:.1f}",
        )
        for g in proofs
        for p in g.get("proofs") or ()
    )
    text = (
        f"Rigorous stage: each constant certified by interval global optimisation to a gap of "
        f"{number(100 * rig['gap'], 3)}% (or what {number(rig['seconds_per_constant'])} s and "
        f"{rig['max_boxes_per_constant']} boxes per constant allowed), on {rig['workers']} worker(s){_engine(rig)}; "
        f"switching surface: {rig['switching']}. The bound is certified for the whole sphere; 'best' is the "
        "value at a point (the true extremum lies between them)."
    )
    blocks: list[Block] = [Paragraph(text)]
    if rows:
        header = ("constant", "statement", "outcome", "bound", "best", "gap", "boxes", "seconds")
        blocks.append(Table(header, rows, status=(2,)))
    return blocks


def _engine(rig: dict) -> str:
    """`` of a Dask cluster (tcp://...)`` where the boxes went to one (docs/cluster.md), else nothing."""
    engine = rig.get("engine") or {}
    return f" of a Dask cluster ({engine['scheduler']})" if engine.get("engine") == "dask" else ""


def _simulations(runs) -> list[Block]:
    if not runs:
        return []
    header = ("run", "controller", "loop", "lambda", "h", "T (s)", "converged", "settling time (s)")
    header += ("bound (s)", "within envelope", "final max |z_i|", "paper")
    rows = []
    for s in runs:
        final = s.get("final_abs_z")
        rows.append(
            (
                "the paper's" if s["scenario"] == "paper" else "reference",
                controller_name(s["controller"]),
                LOOP_NAMES.get(s["loop"], s["loop"]),
                number(s.get("lambda"), 4),
                number(s.get("h"), 3),
                number(s.get("T"), 4),
                yes_no(s.get("converged")),
                number(s.get("settling_time"), 4),
                number(s.get("settling_time_bound"), 4),
                yes_no(s.get("envelope_ok")),
                number(max(final) if isinstance(final, list) and final else final, 3),
                s.get("paper_figure") or "-",
            )
        )
    out: list[Block] = [Heading(2, "Simulations", "simulations"), Table(header, tuple(rows))]
    for s in runs:
        out += _batch(s)
    return out


def _batch(s: dict) -> list[Block]:
    """The Monte-Carlo batch and the lambda bisection of a confirmation run."""
    out: list[Block] = []
    mc, search = s.get("monte_carlo"), s.get("lambda_search")
    if mc:
        out.append(
            Paragraph(
                f"Monte Carlo ({controller_name(s['controller'])}, {LOOP_NAMES.get(s['loop'], s['loop'])}): "
                f"{mc['count']} starts on the spheres of radii {', '.join(number(r) for r in mc['radii'])} "
                f"(seed {mc['seed']}): {mc['converged']} converged, {mc['diverged']} diverged, "
                f"{mc.get('envelope_ok')} within the certified envelope, {mc.get('settling_ok')} within the settling "
                f"bound; settling time median {number(mc.get('settling_time_median'), 3)} s, "
                f"max {number(mc.get('settling_time_max'), 3)} s."
            )
        )
    if search:
        trials = ", ".join(f"{number(time_scale, 4)}: {number(f, 3)}" for time_scale, f in search["trials"])
        out.append(
            Paragraph(
                f"Bisection on lambda from lambda0 = {number(search['lam0'], 4)}: every start converges down to "
                f"lambda_emp = {number(search['lam_emp'], 4)}, not at {number(search['lam_fail'], 4)}; "
                f"lambda0 / lambda_emp = {number(search['ratio'], 3)} (lambda: fraction converged, {trials})."
            )
        )
    return out


def _statements(statements) -> list[Block]:
    if not statements:
        return []
    rows = tuple((s.source, s.text, s.verdict, s.correction or "-", s.evidence) for s in statements)
    return [
        Heading(2, "The paper's statements, checked", "statements"),
        Paragraph(
            "Each row quotes the paper (where: its printed section, theorem or equation), the verdict of this run, "
            "the corrected statement the tool uses instead (for the verdict 'corrected'), and the evidence."
        ),
        Table(("where in the paper", "the paper says", "verdict", "corrected to", "evidence"), rows, status=(2,)),
    ]


def document(report: Report) -> list[Block]:
    """Every block of the report, in reading order."""
    paper = report.paper
    out: list[Block] = [
        Heading(1, report.title),
        Paragraph(
            f'Checks the paper "{paper["title"]}" by {paper["authors"]}. Generated {report.generated} '
            f"in {report.wall_time:.0f} s."
        ),
        Heading(2, "Verdict", "verdict"),
        Bullets(tuple((f.status, f"{f.subject}. {f.text}") for f in report.verdict)),
        Paragraph("Every sentence above is built from the statuses in the tables below."),
        Heading(2, "What the statuses mean", "statuses"),
        Bullets(STATUS_LEGEND),
    ]
    out += _statements(report.statements)
    out += tuning_blocks(report.tuning, check_blocks)
    if report.checks:
        out.append(Heading(2, "Checks", "checks"))
        for check in report.checks:
            out += check_blocks(check)
    out += _simulations(report.simulations)
    if report.figures:
        out.append(Heading(2, "Figures", "figures"))
        out += [Image(f.title, f.file, f.caption) for f in report.figures]
    notes = list(report.notes)
    if report.options:
        notes.append("Budgets of this run: " + ", ".join(f"{k} = {number(v)}" for k, v in report.options.items()))
    if notes:
        out += [Heading(2, "Notes", "notes"), Bullets(tuple(("", n) for n in notes))]
    return out
