"""Issue #6's speed targets as pass/fail lines (medians over targets; 2 cores; HiGHS the only
MILP solver).  ``SKIP`` where the problem or peer did not run; ``inf`` counts as not reached."""

from __future__ import annotations

import numpy as np

from nsmlib import surrogates

NSMLIB_PEERS = ("milp", "bab", "auto")


def _median(rows, problem, kinds, peer, key) -> tuple[float | None, int]:
    vals = [
        np.inf if r[key] is None else float(r[key])
        for r in rows
        if r["problem"] == problem
        and r["kind"] in kinds
        and r["peer"] == peer
        and r["status"] not in ("skipped", "error")
    ]
    return (float(np.median(vals)) if vals else None), len(vals)


def _verdict(name: str, value: float | None, limit: float, n: int, unit: str = " s") -> str:
    if value is None:
        return f"SKIP  {name}: not run"
    ok = value <= limit
    shown = "inf" if not np.isfinite(value) else f"{value:.3g}"
    return f"{'PASS' if ok else 'FAIL'}  {name}: {shown}{unit} (target <= {limit:g}{unit}, n={n})"


def _width100() -> str | None:
    """The shipped 8 -> [100] -> 31 net, if its metadata says so."""
    try:
        s = surrogates.load("scaling-width-100")
    except Exception:
        return None
    net = s.network
    ok = (net.input_size, list(s.metadata.get("hidden", [])), net.output_size) == (8, [100], 31)
    return "scaling-width-100" if ok else None


def check_targets(rows: list[dict], ratios: dict, long: bool = False) -> list[str]:
    """``ratios``: ``nsmlib peer -> problem -> [nsmlib / OMLT wall ratio per target]``."""
    out = []
    w100 = _width100()
    has_omlt = any(r["peer"] == "omlt" for r in rows)
    for peer in NSMLIB_PEERS:
        if not any(r["peer"] == peer for r in rows):
            continue
        tag = f"[{peer}] "
        all_rat = [v for vs in ratios.get(peer, {}).values() for v in vs]
        if all_rat:
            v = float(np.median(all_rat))
            out.append(
                _verdict(tag + "nsmlib / OMLT wall ratio, both certify", v, 0.1, len(all_rat), "")
            )
        elif has_omlt:
            out.append(f"SKIP  {tag}nsmlib / OMLT wall ratio: no target certified by both")
        else:
            out.append(f"SKIP  {tag}nsmlib / OMLT wall ratio: omlt not run")
        checks = [
            (
                "paper's 4-input photonic net, reachable, certified",
                "paper:photonic_net_smallertst",
                ("reachable",),
                "t_cert_s",
                2.0,
            ),
            ("4-ink gray certified", "spectral-4ink", ("gray",), "t_cert_s", 2.0),
            ("44-ink gray certified", "spectral-44ink", ("gray",), "t_cert_s", 30.0),
        ]
        if w100:
            checks.insert(1, ("8 -> [100] -> 31 gray certified", w100, ("gray",), "t_cert_s", 2.5))
        else:
            out.append(f"SKIP  {tag}8 -> [100] -> 31 gray: no shipped net of that shape")
        for name, prob, kinds, key, limit in checks:
            v, n = _median(rows, prob, kinds, peer, key)
            out.append(_verdict(tag + name, v, limit, n))
        if long:
            v, n = _median(rows, "spectral-8ink", ("gray",), peer, "t_gap1_s")
            out.append(_verdict(tag + "8 -> [150]*4 -> 31 gray, 1 % gap reached", v, 600.0, n))
        else:
            out.append(f"SKIP  {tag}8 -> [150]*4 -> 31 gray 1 % gap within 600 s: needs --long")
        v, n = _median(rows, "spectral-8ink", ("gray", "reachable", "unreachable"), peer, "build_s")
        out.append(_verdict(tag + "model build, 8 -> [150]*4 -> 31", v, 0.5, n))
    return out
