"""What a proof file states, as data, and the judge's replay of it.

The process that runs a proof file only *states* claims: :func:`encode_file` turns the Proofs it made (as they are
at the end of the file) into plain JSON: declarations with their sites, assumptions, prose, displayed equations and
claims, every expression a row of one node table (:mod:`toolkit.symbolic.wire`).  Nothing in it is a verdict: a field
the judge does not know is refused, so a file that sends "verified" sends nothing the judge reads.

The judge (:mod:`toolkit.proof.judge`, a fresh interpreter that never runs user code) calls :func:`replay`, which
makes fresh :class:`~toolkit.proof.Proof` objects and states every declaration and claim again through the same
public methods, at the sites the data gives: every check of hygiene (declared symbols, assumptions, shapes,
redeclaration) runs again in the judge, and every derived value (a derivative claim's dV/dt, the goals, the
witnesses) is computed there.  What the judge checks and renders is exactly what it replayed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

from toolkit.core.errors import ToolkitValueError
from toolkit.proof import kernel, wire
from toolkit.proof.claimdata import claim_entry, fingerprint
from toolkit.proof.document import _SITE, Claim, Proof, ProofError, Union
from toolkit.proof.domain import Role

#: Version of the statement format.
FORMAT = 1
_CLAIM_KINDS = ("identity", "sign", "derivative", "printed")


class StatementError(ToolkitValueError):
    """A statement the judge refuses (not JSON of the expected shape): names the field."""


# ------------------------------------------------------------------------------------------------- stating (user)


def _display(enc: wire.Encoder, x: object) -> object:
    """A displayed equation's side: a row, a LaTeX string as written, or (not a readable expression) its LaTeX."""
    if x is None:
        return None
    if isinstance(x, str):
        return {"tex": x}
    try:
        return enc.ref(x)
    except (wire.Unencodable, TypeError, ValueError):
        try:
            return {"tex": sp.latex(x)}
        except Exception:
            return {"tex": str(x)}


def _proof_entry(enc: wire.Encoder, pf: Proof, emitted: set[int]) -> dict[str, object]:
    claims: list[Claim] = []
    for c in list(pf.claims) + [b for k, b in pf.blocks if k == "claim"]:
        if isinstance(c, Claim) and not any(c is d for d in claims) and id(c) not in emitted:
            claims.append(c)
    blocks: list[list] = []
    for kind, block in pf.blocks:
        if kind == "text":
            blocks.append(["text", str(block)])
        elif kind == "equation":
            lhs, rhs, tag = block
            blocks.append(["equation", _display(enc, lhs), _display(enc, rhs), None if tag is None else str(tag)])
        elif kind == "claim":
            k = next((i for i, c in enumerate(claims) if c is block), None)
            if k is not None:
                blocks.append(["claim", k])
    entries = []
    for c in claims:
        emitted.add(id(c))
        entry = claim_entry(enc, c)
        made = pf.fingerprints.get(c.id)
        if made is None:
            entry["changed"] = "added to the proof's claims directly, not by a claim method"
        elif made != fingerprint(c):
            entry["changed"] = "changed after it was made"
        entries.append(entry)
    sites = list(pf.assumption_sites) + [pf.site] * max(0, len(pf.assumptions) - len(pf.assumption_sites))
    return {
        "title": str(pf.title), "paper_section": str(pf.paper_section or ""),
        "site": [str(pf.site[0]), int(pf.site[1])],
        "declarations": [[enc.ref(sym), str(role), str(sign), None if lo is None else enc.ref(lo),
                          None if hi is None else enc.ref(hi), str(file), int(line)]
                         for sym, role, sign, lo, hi, file, line in pf.declarations],
        "assumptions": [[enc.ref(c.expr), bool(c.strict), str(f), int(ln)]
                        for c, (f, ln) in zip(pf.assumptions, sites, strict=False)],
        "notation": [[enc.ref(k), enc.ref(v)] for k, v in pf.display_notation.items()],
        "example_ranges": [[enc.ref(k), enc.ref(lo), enc.ref(hi)] for k, (lo, hi) in pf.example_bounds.items()],
        "blocks": blocks,
        "claims": entries,
    }


def encode_file(proofs: Sequence[Proof]) -> dict[str, object]:
    """The statement of a proof file: its Proofs as data (a Proof that cannot be stated is left out with its
    reason, which makes the file an error)."""
    enc = wire.Encoder()
    entries, problems = [], []
    emitted: set[int] = set()
    seen: list[Proof] = []
    for pf in proofs:
        if any(pf is q for q in seen):
            continue
        seen.append(pf)
        try:
            entries.append(_proof_entry(enc, pf, emitted))
        except (wire.Unencodable, TypeError, ValueError, AttributeError) as exc:
            problems.append(f"{pf.site[0]}:{pf.site[1]}: the Proof '{pf.title}' cannot be stated to the checker: "
                            f"{exc}")
    for pf in seen:
        stated = {c.id for c in pf.claims} | {b.id for k, b in pf.blocks if k == "claim" and isinstance(b, Claim)}
        removed = sorted(set(pf.fingerprints) - stated)
        if removed:
            problems.append(f"{pf.site[0]}:{pf.site[1]}: the Proof '{pf.title}' lost claim(s) {', '.join(removed)} "
                            "after making them; a claim once made is checked: remove its line instead")
    return {"format": FORMAT, "table": enc.table(), "proofs": entries, "problems": problems}


# ------------------------------------------------------------------------------------------------ replay (judge)


def _field(entry: Mapping, key: str, kind: type | tuple[type, ...], where: str, optional: bool = False) -> object:
    if key not in entry:
        if optional:
            return None
        raise StatementError(f"{where}: field '{key}' is missing")
    value = entry[key]
    if value is None and optional:
        return None
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is int):
        raise StatementError(f"{where}: field '{key}' has the wrong type")
    return value


def _only(entry: object, keys: set[str], where: str) -> Mapping:
    if not isinstance(entry, dict):
        raise StatementError(f"{where}: not an object")
    unknown = set(entry) - keys
    if unknown:
        # in particular no verdict: a statement carries claims, never their outcomes
        raise StatementError(f"{where}: unknown field(s) {sorted(unknown)}; a statement states claims only")
    return entry


_PROOF_KEYS = {"title", "paper_section", "site", "declarations", "assumptions", "notation", "example_ranges",
               "blocks", "claims"}
_CLAIM_KEYS = {"kind", "id", "label", "expect", "file", "line", "error", "changed", "region", "lhs", "rhs", "sign",
               "states", "V", "dynamics", "correction", "equation", "note", "as_printed", "notation", "ranges",
               "union", "transcription", "inherits", "reading"}


@dataclass(frozen=True)
class Replayed:
    """The judge's Proofs, replayed from a statement, and what makes the file an error (or None)."""

    proofs: tuple[Proof, ...]
    error: str | None
    #: Per claim id: how it differs from the claim as made (shown beside its verdict).
    changed: dict[str, str]


def replay(data: object) -> Replayed:
    """Fresh Proofs that state again, through the public methods, everything ``data`` (from :func:`encode_file`)
    states.  A statement that cannot be read, or a ProofError on replay, ends the replay with the file's error;
    the Proofs replayed before it are kept (they are checked, as when a file fails part-way)."""
    data = _only(data, {"format", "table", "proofs", "problems"}, "statement")
    if data.get("format") != FORMAT:
        raise StatementError(f"statement: not of format {FORMAT}")
    built = wire.decode(data.get("table"))
    proofs: list[Proof] = []
    changed: dict[str, str] = {}
    used: set[str] = set()
    problems = data.get("problems") or []
    if not isinstance(problems, list) or not all(isinstance(p, str) for p in problems):
        raise StatementError("statement: 'problems' must be a list of strings")
    entries = _field(data, "proofs", list, "statement")
    try:
        for k, entry in enumerate(entries):
            proofs.append(_replay_proof(built, entry, f"proof {k + 1}", used, changed))
    except ProofError as exc:
        return Replayed(tuple(proofs), str(exc), changed)
    return Replayed(tuple(proofs), "; ".join(problems) if problems else None, changed)


def _site(value: object, where: str) -> tuple[str, int]:
    if (not isinstance(value, list) or len(value) != 2 or not isinstance(value[0], str)
            or isinstance(value[1], bool) or not isinstance(value[1], int)):
        raise StatementError(f"{where}: a site is [file, line]")
    return value[0], value[1]


class _At:
    """Replay at a stated site: the methods' own ``file:line`` for messages and claims."""

    def __init__(self, file: str, line: int) -> None:
        self.site = (str(file), int(line))

    def __enter__(self) -> None:
        self.token = _SITE.set(self.site)

    def __exit__(self, *exc: object) -> None:
        _SITE.reset(self.token)


def _row(built: list, ref: object, where: str) -> object:
    try:
        return wire.at(built, ref)
    except wire.WireError as exc:
        raise StatementError(f"{where}: {exc}") from None


def _replay_proof(built: list, entry: object, where: str, used: set[str], changed: dict[str, str]) -> Proof:
    entry = _only(entry, _PROOF_KEYS, where)
    file, line = _site(entry.get("site"), where)
    with _At(file, line):
        pf = Proof(str(_field(entry, "title", str, where)), str(_field(entry, "paper_section", str, where)))
    pf.used_ids = used
    for k, d in enumerate(_field(entry, "declarations", list, where)):
        w = f"{where}, declaration {k + 1}"
        if not isinstance(d, list) or len(d) != 7:
            raise StatementError(f"{w}: a declaration is [symbol, role, sign, lower, upper, file, line]")
        sym, role, sign = _row(built, d[0], w), d[1], d[2]
        try:
            role = Role(role)
        except ValueError:
            raise StatementError(f"{w}: unknown role {str(role)[:40]!r}") from None
        if sign not in ("real", "positive"):
            raise StatementError(f"{w}: unknown sign {str(sign)[:40]!r}")
        lo = None if d[3] is None else _row(built, d[3], w)
        hi = None if d[4] is None else _row(built, d[4], w)
        dfile, dline = _site([d[5], d[6]], w)
        name = str(sym.func) if isinstance(sym, sp.core.function.AppliedUndef) else str(sym)
        bounds = {name: (lo, hi)} if (lo is not None or hi is not None) else None
        with _At(dfile, dline):
            pf._declare([sym], role, bounds, sign, time_varying=role is Role.TIME_VARYING)
    for k, a in enumerate(_field(entry, "assumptions", list, where)):
        w = f"{where}, assumption {k + 1}"
        if not isinstance(a, list) or len(a) != 4 or not isinstance(a[1], bool):
            raise StatementError(f"{w}: an assumption is [expression, strict, file, line]")
        afile, aline = _site([a[2], a[3]], w)
        with _At(afile, aline):
            pf.assume(kernel.Constraint(_row(built, a[0], w), a[1], "assumption"))
    for k, pair in enumerate(_field(entry, "notation", list, where)):
        w = f"{where}, notation {k + 1}"
        if not isinstance(pair, list) or len(pair) != 2:
            raise StatementError(f"{w}: a notation entry is [expression, paper symbol]")
        key, value = _row(built, pair[0], w), _row(built, pair[1], w)
        if not isinstance(key, sp.Basic) or not isinstance(value, sp.Basic):
            raise StatementError(f"{w}: a notation entry maps expressions")
        pf.display_notation[key] = value  # display only: never part of a verdict
    for k, rng in enumerate(_field(entry, "example_ranges", list, where)):
        w = f"{where}, example range {k + 1}"
        if not isinstance(rng, list) or len(rng) != 3:
            raise StatementError(f"{w}: an example range is [symbol, low, high]")
        lo, hi = _row(built, rng[1], w), _row(built, rng[2], w)
        if not (isinstance(lo, sp.Expr) and isinstance(hi, sp.Expr) and lo.is_number and hi.is_number):
            raise StatementError(f"{w}: an example range's ends are numbers")
        pf.example_bounds[_row(built, rng[0], w)] = (lo, hi)  # chooses a readable example point only
    claims = _field(entry, "claims", list, where)
    done: set[int] = set()
    for k, block in enumerate(_field(entry, "blocks", list, where)):
        w = f"{where}, block {k + 1}"
        if not isinstance(block, list) or not block:
            raise StatementError(f"{w}: not a block")
        if block[0] == "text" and len(block) == 2 and isinstance(block[1], str):
            pf.text(block[1])
        elif block[0] == "equation" and len(block) == 4:
            tag = block[3]
            if tag is not None and not isinstance(tag, str):
                raise StatementError(f"{w}: an equation's tag is text")
            pf.equation(_display_side(built, block[1], w), _display_side(built, block[2], w), tag=tag)
        elif block[0] == "claim" and len(block) == 2 and isinstance(block[1], int) \
                and not isinstance(block[1], bool) and 0 <= block[1] < len(claims) and block[1] not in done:
            done.add(block[1])
            _replay_claim(pf, built, claims[block[1]], f"{where}, claim {block[1] + 1}", changed)
        else:
            raise StatementError(f"{w}: not a text, equation or claim block")
    for k, c in enumerate(claims):
        if k not in done:
            _replay_claim(pf, built, c, f"{where}, claim {k + 1}", changed)
    return pf


def _display_side(built: list, value: object, where: str) -> object:
    if value is None:
        return None
    if isinstance(value, dict) and set(value) == {"tex"} and isinstance(value["tex"], str):
        return value["tex"]
    return _row(built, value, where)


def _region(built: list, value: object, where: str) -> list[kernel.Constraint] | None:
    if value is None:
        return None
    if not isinstance(value, list):
        raise StatementError(f"{where}: a region is a list of [expression, strict]")
    out = []
    for r in value:
        if not isinstance(r, list) or len(r) != 2 or not isinstance(r[1], bool):
            raise StatementError(f"{where}: a region is a list of [expression, strict]")
        out.append(kernel.Constraint(_row(built, r[0], where), r[1], "region"))
    return out or None


def _replay_claim(pf: Proof, built: list, entry: object, where: str, changed: dict[str, str]) -> None:
    entry = _only(entry, _CLAIM_KEYS, where)
    kind = _field(entry, "kind", str, where)
    label = _field(entry, "label", str, where)
    cid = _field(entry, "id", str, where)
    expect = _field(entry, "expect", str, where)
    file, line = _site([entry.get("file"), entry.get("line")], where)
    note = _field(entry, "changed", str, where, optional=True)
    error = _field(entry, "error", str, where, optional=True)
    if kind not in _CLAIM_KINDS:
        raise StatementError(f"{where}: unknown claim kind {kind[:40]!r}")
    with _At(file, line):
        if error is not None:
            claim = pf.stated_error(file, line, kind, label, cid, expect, error)
        else:
            region = _region(built, entry.get("region"), where)
            union = entry.get("union")
            if union is not None:
                if region or not isinstance(union, list) or len(union) < 2:
                    raise StatementError(f"{where}: a union region is a list of at least two regions, alone")
                region = Union(tuple(_region(built, alt, where) or () for alt in union))
            if kind == "identity":
                claim = pf.identity(label, _row(built, entry.get("lhs"), where), _row(built, entry.get("rhs"), where),
                                    id=cid, expect=expect, region=region)
            elif kind == "sign":
                states = entry.get("states")
                if not isinstance(states, list):
                    raise StatementError(f"{where}: a sign claim's states are a list")
                claim = pf.sign(label, _row(built, entry.get("lhs"), where), _field(entry, "sign", str, where),
                                states=[_row(built, s, where) for s in states], id=cid, expect=expect, region=region)
            elif kind == "derivative":
                dynamics = entry.get("dynamics")
                if not isinstance(dynamics, list) or not all(isinstance(p, list) and len(p) == 2 for p in dynamics):
                    raise StatementError(f"{where}: a derivative claim's dynamics are a list of [symbol, rate]")
                rates = {_row(built, a, where): _row(built, r, where) for a, r in dynamics}
                if len(rates) != len(dynamics):
                    raise StatementError(f"{where}: a rate is given twice")
                claim = pf.derivative(label, _row(built, entry.get("V"), where), rates,
                                      _row(built, entry.get("rhs"), where), id=cid, expect=expect, region=region)
            else:
                if region:
                    raise StatementError(f"{where}: a printed-equation check has no region")
                if expect != "verified":
                    raise StatementError(f"{where}: a printed-equation check has no expected outcome")
                pairs = entry.get("notation") or []
                ranges = entry.get("ranges") or []
                if not isinstance(pairs, list) or not isinstance(ranges, list):
                    raise StatementError(f"{where}: notation and ranges are lists")
                notation = {_row(built, p[0], where): _row(built, p[1], where) for p in pairs
                            if isinstance(p, list) and len(p) == 2}
                example = {_row(built, r[0], where): (_row(built, r[1], where), _row(built, r[2], where))
                           for r in ranges if isinstance(r, list) and len(r) == 3}
                correction = entry.get("correction")
                claim = pf.printed(_field(entry, "equation", str, where), _row(built, entry.get("lhs"), where),
                                   _row(built, entry.get("rhs"), where), label=label,
                                   correction=None if correction is None else _row(built, correction, where),
                                   note=_field(entry, "note", str, where, optional=True) or "", id=cid,
                                   as_printed=_field(entry, "as_printed", str, where, optional=True),
                                   notation=notation, example_ranges=example,
                                   **{k: _field(entry, k, str, where, optional=True) or ""
                                      for k in ("transcription", "inherits", "reading")})
    if note is not None:
        changed[claim.id] = note
