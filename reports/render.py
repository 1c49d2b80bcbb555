"""Markdown and self-contained HTML renderings of a :class:`reports.model.Report`, and the writer
that owns the report folder."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from .figures import draw
from .model import Report
from .output import stamp, write_folder

__all__ = ["markdown", "html_page", "write_report", "summary_rows", "lyapunov_lines"]

CONSTANTS = (
    ("H1 c", "hypotheses", "H1", "c"),
    ("H2 max d_rV1 u0", "hypotheses", "H2", "max_drV1_u0"),
    ("H3 v1", "hypotheses", "H3", "v1"),
    ("Theorem 1 A", "theorem1", None, "A"),
    ("Theorem 1 d", "theorem1", None, "d"),
    ("Theorem 2 phi*", "theorem2", None, "phi_star"),
    ("Theorem 2 lambda0", "theorem2", None, "lambda0"),
    ("Theorem 3 delta0", "theorem3", None, "delta0"),
    ("Theorem 3 reset margin m_R", "theorem3", None, "reset_margin"),
    ("Theorem 3 lambda0", "theorem3", None, "lambda0"),
    ("Proposition 1 delta0'", "prop1", None, "delta0"),
    ("Proposition 1 lambda0", "prop1", None, "lambda0"),
)


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def summary_rows(check: dict) -> list[tuple[str, str, str, str, str]]:
    """``(constant, status, value, sampled, certified)`` for one check."""
    rows = []
    for label, group, sub, key in CONSTANTS:
        g = check[group][sub] if sub else check[group]
        rows.append(
            (label, g["status"], _fmt(g.get(key)), _fmt(g.get(f"{key}_sampled")), _fmt(g.get(f"{key}_certified")))
        )
    return rows


def lyapunov_lines(check: dict) -> list[str]:
    """Which ``V1`` a check used; for a synthesised one its LP record and its nonzero ``theta``."""
    syn = check.get("synthesis")
    if check["input"].get("lyapunov", "hong") == "hong" or syn is None:
        return ["Lyapunov function: Hong's V1 (THEORY 1.1)."]
    lines = [
        f"Lyapunov function: synthesised V = F + W_r, V1 = V^lam / lam (issue 6); synthesis {syn['status']} "
        f"(sampled): margin eta = {_fmt(syn['eta'])}, {syn['constraints']} LP constraints x "
        f"{syn['coefficients']} coefficients, {syn['rounds']} cutting-plane rounds, {syn['validated']} fresh "
        f"samples checked with {syn['violations']} violations, {syn['seconds']:.1f} s "
        f"({syn['lp_seconds']:.1f} s in the LP)."
    ]
    if syn.get("theta") is not None:
        terms = [f"{t:+.6g} {n}" for n, t in zip(syn["names"], syn["theta"]) if t != 0]
        lines.append("F = " + " ".join(terms) if terms else "F = 0")
    if syn.get("message"):
        lines.append(syn["message"] + ".")
    return lines


def _check_title(check: dict) -> str:
    i = check["input"]
    family = "synthesised V1" if i.get("lyapunov", "hong") == "synthesised" else "Hong's V1"
    return (
        f"{i['controller']}, r = {i['order']}, l = {tuple(i['gains'])}, kP = {i['kP']}, kI = {i['kI']}, {family} "
        f"({i['samples']} samples{', rigorous stage' if check.get('rigorous') else ', sampled only'})"
    )


def markdown(report: Report) -> str:
    out = [
        f"# {report.title}",
        "",
        f"Generated {report.generated} in {report.wall_time:.0f} s.",
        "",
        "Statuses: *sampled* = extremum over finitely many sphere points (an optimistic estimate); "
        "*certified* = proved on the whole sphere by interval branch-and-bound; *refuted* = a "
        "counterexample confirmed in high precision; *uncertified* = the proof ran out of budget; "
        "*not_applicable* = a hypothesis it needs failed.",
        "",
    ]
    for check in report.checks:
        out += [
            f"## Check: {_check_title(check)}",
            "",
            "| constant | status | value | sampled | certified |",
            "| --- | --- | --- | --- | --- |",
        ]
        out += [f"| {' | '.join(row)} |" for row in summary_rows(check)]
        out += [""] + lyapunov_lines(check)
        ce = check["hypotheses"]["H1"]["counterexample"]
        if ce:
            out += [
                "",
                f"H1 counterexample at z = {tuple(round(c, 6) for c in ce['point'])}: "
                f"V1dot / V1^(1/2) = {ce['value_high_precision']} (50 digits).",
            ]
        if check["hypotheses"]["H1"].get("reason"):
            out.append(f"- H1: {check['hypotheses']['H1']['reason']}")
        for group in ("theorem1", "theorem2", "theorem3", "prop1"):
            if check[group].get("reason"):
                out.append(f"- {group}: {check[group]['reason']}")
        out.append("")
    if report.tuning is not None:
        t = report.tuning
        out += [
            "## Admissible tuning",
            "",
            f"{t['message']}: l = {t['gains']}, kP = {t['kP']}, kI = {t['kI']}, "
            f"lambda = {_fmt(t['lambda'])} (levels: {t['levels']}).",
            "",
        ]
    if report.simulations:
        out += [
            "## Simulations",
            "",
            "| scenario | controller | lambda | h | T | converged | settling time | "
            "bound | envelope ok | final max abs z |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for s in report.simulations:
            final = s.get("final_abs_z")
            final = max(final) if isinstance(final, list) and final and not isinstance(final[0], list) else final
            out.append(
                "| "
                + " | ".join(
                    _fmt(s.get(k))
                    for k in (
                        "scenario",
                        "controller",
                        "lambda",
                        "h",
                        "T",
                        "converged",
                        "settling_time",
                        "settling_time_bound",
                        "envelope_ok",
                    )
                )
                + f" | {_fmt(final)} |"
            )
        out.append("")
    out += [
        "## The paper's statements, checked",
        "",
        "| where | statement | verdict | evidence |",
        "| --- | --- | --- | --- |",
    ]
    out += [f"| {s.source} | {s.text} | **{s.verdict}** | {s.evidence} |" for s in report.statements]
    out.append("")
    if report.figures:
        out += ["## Figures", ""]
        for f in report.figures:
            out += [f"### {f.title}", "", f"![{f.title}]({f.file})", "", f.caption, ""]
    out += [f"- {n}" for n in report.notes]
    return "\n".join(out) + "\n"


def html_page(report: Report, directory: Path) -> str:
    """A self-contained page: the figures are embedded as data URIs, so it opens offline anywhere."""
    e = html.escape
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{e(report.title)}</title>",
        "<style>body{font-family:sans-serif;max-width:70em;margin:auto;padding:1em}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em}"
        ".certified{color:#060}.refuted{color:#a00}.sampled{color:#005}.uncertified{color:#a60}</style>",
        f"</head><body><h1>{e(report.title)}</h1><p>Generated {e(report.generated)} in {report.wall_time:.0f} s.</p>",
    ]
    for check in report.checks:
        parts.append(
            f"<h2>Check: {e(_check_title(check))}</h2><table><tr><th>constant</th><th>status</th>"
            "<th>value</th><th>sampled</th><th>certified</th></tr>"
        )
        for label, status, value, sampled, cert in summary_rows(check):
            parts.append(
                f"<tr><td>{e(label)}</td><td class='{e(status)}'>{e(status)}</td><td>{e(value)}</td>"
                f"<td>{e(sampled)}</td><td>{e(cert)}</td></tr>"
            )
        parts.append("</table>" + "".join(f"<p>{e(line)}</p>" for line in lyapunov_lines(check)))
    parts.append(
        "<h2>The paper's statements, checked</h2><table><tr><th>where</th><th>statement</th>"
        "<th>verdict</th><th>evidence</th></tr>"
    )
    for s in report.statements:
        parts.append(
            f"<tr><td>{e(s.source)}</td><td>{e(s.text)}</td><td><b>{e(s.verdict)}</b></td><td>{e(s.evidence)}</td></tr>"
        )
    parts.append("</table>")
    if report.figures:
        parts.append("<h2>Figures</h2>")
    for f in report.figures:
        data = base64.b64encode((Path(directory) / f.file).read_bytes()).decode()
        parts.append(
            f"<h3>{e(f.title)}</h3><img alt='{e(f.title)}' src='data:image/png;base64,{data}'><p>{e(f.caption)}</p>"
        )
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(report: Report, out: Path, option: str = "--out") -> Path:
    """Write ``report.json``, ``report.md``, ``report.html`` and every figure into the folder ``out``,
    under the rule of :mod:`reports.output`: a new or empty folder, or one holding an earlier report
    (whose own files alone are replaced); everything is staged first, so a failure changes nothing.
    ``report.json`` lists the files the report consists of."""

    def fill(stage: Path) -> list[str]:
        for figure in report.figures:
            draw(figure, stage)
        names = [f.file for f in report.figures] + ["report.md", "report.html", "report.json"]
        (stage / "report.md").write_text(markdown(report))
        (stage / "report.html").write_text(html_page(report, stage))
        data = stamp(dict(report.to_dict(), files=names))
        (stage / "report.json").write_text(json.dumps(data, indent=2, allow_nan=False))
        return names

    return write_folder(Path(out), "report.json", fill, option)
