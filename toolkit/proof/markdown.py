"""A checked :class:`~toolkit.proof.Proof` as a Markdown document: every step's LaTeX with its verdict beside it."""

from __future__ import annotations

import sympy as sp

from toolkit.proof.claims import ClaimResult, Erratum, Status, erratum_text
from toolkit.proof.document import Claim, Proof

_MARK = {
    Status.VERIFIED: "✅ **verified**",
    Status.REFUTED: "❌ **refuted**",
    Status.INCONCLUSIVE: "⚠️ **inconclusive**",
    Status.ERRATUM: "📝 **erratum in the paper**",
    Status.ERROR: "💥 **checker error**",
}


def _tex(x: object) -> str:
    return x if isinstance(x, str) else sp.latex(x)


def _display(body: str, tag: str | None = None) -> str:
    tag_tex = rf" \tag{{{tag.strip('()')}}}" if tag else ""
    return f"$$\n{body}{tag_tex}\n$$"


def _point(p: dict[str, object]) -> str:
    return ", ".join(f"{k} = {v}" for k, v in p.items())


def verdict_line(res: ClaimResult) -> str:
    """One line: the verdict, the kernel's certificate (or why there is none), and the counterexample."""
    line = f"{_MARK[res.status]} — {res.method}"
    if res.changed:
        line += f" (this claim was {res.changed}: checked as it is at the end of the file)"
    if res.expected == "refuted":
        line += " (expected: refuted)"
    if res.counterexample_exact:
        line += f"; counterexample: {_point(res.counterexample_exact)}"
        if res.enclosure is not None:
            line += f" (value there: {res.enclosure})"
    return line


def _domain(proof: Proof, claim: Claim) -> str:
    """The declared ranges of the claim's symbols, one line."""
    parts = []
    names = set()
    for e in (claim.lhs, claim.rhs, claim.V, claim.correction):
        if e is not None:
            names |= {str(s) for s in sp.sympify(e).free_symbols}
            names |= {str(f.func) for f in sp.sympify(e).atoms(sp.core.function.AppliedUndef)}
    for d in proof.declared.values():
        if d.name not in names:
            continue
        rng = "> 0" if d.sign == "positive" else "real"
        if d.lower is not None or d.upper is not None:
            rng += f" in ({'-oo' if d.lower is None else sp.latex(d.lower)}, "
            rng += f"{'oo' if d.upper is None else sp.latex(d.upper)})"
        parts.append(f"${sp.latex(d.symbol)}$ {d.role.value} {rng}")
    return "Domain: " + "; ".join(parts) if parts else ""


def _claim_block(proof: Proof, claim: Claim, res: ClaimResult | None) -> str:
    eq = f" (Eq. {claim.equation})" if claim.equation and claim.equation not in claim.label else ""
    out = [f"**{claim.label}**{eq}"]
    if claim.error is not None:
        out.append(f"> 💥 **malformed claim**: {claim.error}")
        return "\n\n".join(out)
    if claim.kind == "identity":
        lhs, rhs = claim.shown or (claim.lhs, claim.rhs)
        out.append(_display(f"{_tex(lhs)} = {_tex(rhs)}"))
    elif claim.kind == "sign":
        states = ", ".join(map(sp.latex, claim.states))
        out.append(_display(rf"{_tex(claim.lhs)} \quad\text{{is {claim.sign.value} in }} ({states})"))
    elif claim.kind == "derivative":
        out.append(_display(rf"V = {_tex(claim.V)}"))
        rates = r",\quad ".join(rf"\dot{{{sp.latex(a)}}} = {_tex(r)}" for a, r in claim.dynamics)
        if rates:
            out.append("along")
            out.append(_display(rates))
        out.append(_display(rf"\dot V = {_tex(claim.value)} = {_tex(claim.rhs)}"))
    elif claim.kind == "printed":
        out.extend(_printed_block(proof, claim, res))
    domain = _domain(proof, claim)
    if domain:
        out.append(domain)
    if res is not None:
        if res.statement:
            out.append(f"Statement: {res.statement}.")
        out.append("> " + verdict_line(res))
        if res.residual:
            out.append(f"> residual: `{res.residual}`")
    return "\n\n".join(out)


def _printed_block(proof: Proof, claim: Claim, res: ClaimResult | None) -> list[str]:
    """A printed-equation claim: the paper's equation verbatim, the transcription checked, and for an erratum the
    derived form and the residual in the paper's notation with an example point."""
    out = []
    if claim.as_printed:
        out.append("As printed in the paper:")
        out.append(_display(claim.as_printed, claim.equation))
        out.append("Transcribed for the check:")
        out.append(_display(_tex(claim.lhs)))
    else:
        out.append("As printed:")
        out.append(_display(_tex(claim.lhs), claim.equation))
    erratum = proof.erratum_of.get(claim.id) if res is not None and res.status is Status.ERRATUM else None
    if erratum is not None:
        out.append(("Derived" if claim.correction is None else "Corrected") + " (in the paper's notation):")
        out.append(_display(erratum.derived_paper_latex or erratum.derived_latex))
        if erratum.residual_latex:
            out.append("Printed − derived:")
            out.append(_display(erratum.residual_latex))
        if erratum.example:
            out.append(example_line(erratum.example))
    elif res is not None and res.status is Status.ERRATUM:
        out.append("Derived:" if claim.correction is None else "Corrected:")
        out.append(_display(_tex(claim.correction if claim.correction is not None else claim.rhs)))
    if claim.note:
        out.append(f"*{claim.note}*")
    if claim.inherits:
        out.append(f"*A repeat of the error of Eq. {claim.inherits} (counted there).*")
    if claim.reading:
        out.append(f"*Holds under another reading, so an inconsistency between readings and not an erratum: "
                   f"{claim.reading}.*")
    if claim.transcription:
        out.append(f"*Source text, not an error of the paper: {claim.transcription}.*")
    return out


def example_line(example: dict) -> str:
    """One line: the example point and the exact values of both sides there."""
    def val(v: object) -> str:
        return "(" + ", ".join(map(str, v)) + ")" if isinstance(v, list) else str(v)

    where = _point(example.get("point") or {})
    return (f"Example (exact, confirmed by the kernel): at {where}: printed = `{val(example.get('printed'))}`, "
            f"derived = `{val(example.get('derived'))}`")


def _cell(tex: str) -> str:
    return f"${tex}$".replace("\n", " ").replace("|", r"\|") if tex else ""


def errata_table(errata: list[Erratum]) -> str:
    """The errata found, as a Markdown table: the equation as the paper prints it, the derived (or corrected) form
    and the residual printed − derived in the paper's notation, and the note."""
    if not errata:
        return ""
    rows = ["| Eq. | as printed | derived (paper notation) | printed − derived | note |", "|---|---|---|---|---|"]
    for e in errata:
        printed = e.as_printed_latex or e.printed_latex
        derived = e.derived_paper_latex or e.derived_latex
        rows.append(f"| {e.equation} | {_cell(printed)} | {_cell(derived)} | {_cell(e.residual_latex)} | "
                    f"{erratum_text(e.to_json())} |".replace("\n", " "))
    return "\n".join(rows)


def render(proof: Proof, source_name: str) -> str:
    """The Markdown document of a checked proof."""
    parts = [f"# {proof.title}"]
    if proof.paper_section:
        parts.append(f"*{proof.paper_section}*")
    parts.append(f"*Generated by `fabc check` from `{source_name}`; do not edit by hand.*")
    for kind, block in proof.blocks:
        if kind == "text":
            parts.append(str(block))
        elif kind == "equation":
            lhs, rhs, tag = block
            body = _tex(lhs) if rhs is None else f"{_tex(lhs)} = {_tex(rhs)}"
            parts.append(_display(body, tag))
        else:
            parts.append(_claim_block(proof, block, proof.results.get(block.id)))
    counts: dict[str, int] = {}
    for res in proof.results.values():
        counts[res.status.value] = counts.get(res.status.value, 0) + 1
    parts.append("## Summary\n\n" + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
    table = errata_table(proof.errata)
    if table:
        parts.append("## Errata found\n\n" + table)
    return "\n\n".join(parts) + "\n"
