"""Rebuild the shipped surrogates: ``python -m nsmlib.surrogates.build [NAME ...] [--quick]``.

For each recipe the script samples the recipe's simulator (:mod:`nsmlib.physics`), trains the
architecture once per training variant (plain, L1 sparsity, ReLU stability, pruning; see
:mod:`nsmlib.surrogates.training`), and measures every variant: validation RMSE against the
simulator, unstable ReLUs under interval and LP bounds, and how fast it inverts (seeded targets of
its domain, a short time limit each).  It ships the variant that inverts fastest among those whose
validation RMSE stays within ``1.25 x`` the plain fit's (most targets certified, then fewest
binaries, then smallest gap: a deterministic order, so a rebuild ships the same variant), and
records the whole comparison in the surrogate's metadata and in ``nsmlib/surrogates/REPORT.md``.

Training runs on normalised data: inputs scaled to ``[0, 1]`` and outputs standardised; both
maps are folded exactly into the first and last affine layers, so the shipped network takes
designs in the simulator's own units and predicts its outputs.  Deterministic given the seeds
(CPU, one torch thread).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nsmlib.network import AffineLayer, NetworkDefinition
from nsmlib.surrogates import DATA

REPORT = Path(__file__).resolve().parent / "REPORT.md"
ACCURACY_SLACK = 1.25

VARIANTS: dict[str, dict] = {
    "plain": {},
    "l1": {"l1": 3e-6},
    "stability": {"stability": 0.03},
    "strong stability": {"stability": 0.1},
    "prune": {"prune": 0.4},
    "l1+stability": {"l1": 3e-6, "stability": 0.03},
}
# The scaling family (the paper's Fig. 8) is trained by ONE recipe, so that its nets differ only
# in depth or width: the same samples, epochs, seed, optimiser settings and regulariser weights,
# and no per-net variant selection.  No stability or L1 weight: any that keeps the deep nets
# from fitting collapses them (measured on 12 x 50, 60 epochs: stability 0.001 -> val RMSE 0.63
# of the spread, 0.003 -> 0.61, 0.01 -> 0.63, L1 3e-6 -> 0.94, against 0.26 plain), and the
# width nets must see the same weight.  A longer run at a lower rate than the default fits the
# deep nets best (12 x 50: 0.27 at lr 3e-3 and 60 epochs, 0.26 at lr 2e-3 and 120 epochs;
# lr 1e-2, 3e-4 or batches of 64 do worse).
VARIANTS["scaling"] = {"lr": 2e-3, "l1": 0.0, "stability": 0.0}
SCALING_VARIANTS = ["scaling"]
SCALING_SAMPLES, SCALING_EPOCHS = 20000, 120


def _recipe(simulator, hidden, samples, epochs, domain, targets, variants=None) -> dict:
    r = {
        "simulator": simulator,
        "hidden": hidden,
        "samples": samples,
        "epochs": epochs,
        "domain": domain,
        "targets": targets,
    }
    if variants is not None:
        r["variants"] = variants
    return r


RECIPES: dict[str, dict] = {
    "demo-peaks-2": _recipe("peaks-2", [32, 32], 6000, 300, "demo", "held-out", ["plain"]),
    "demo-peaks-4": _recipe("peaks-4", [64, 64], 12000, 300, "demo", "held-out", ["plain"]),
    "spectral-4ink": _recipe("halftone-cmyk", [100] * 4, 20000, 100, "spectral", "gray"),
    "spectral-8ink": _recipe("halftone-8ink", [150] * 4, 20000, 60, "spectral", "gray"),
    "spectral-44ink": _recipe("halftone-44ink", [50, 50], 30000, 100, "spectral", "gray"),
    "photonics-4shell": _recipe(
        "nanosphere-4shell", [100, 50, 100], 12000, 300, "photonics", "held-out"
    ),
    "contoning-11ink": _recipe("contoning-11ink", [50] * 3, 20000, 100, "contoning", "held-out"),
}
# the paper's metasurface surrogate (4 x 500 dense with batch normalisation, 3 transposed
# convolutions, 1 convolution), scaled down to what a build of about 15 minutes on one core fits
RECIPES["metasurface-8cyl"] = {
    **_recipe("metasurface-4cyl", [256, 256, 256, 600], 30000, 120, "metasurface", "held-out",
              ["plain"]),
    "architecture": {"fc": [256, 256, 256, 600], "start": [8, 75],
                     "up": [[8, 4, 2, 1], [8, 4, 2, 1], [4, 3, 1, 1]], "kernel": 5},
}  # fmt: skip
for _d in (6, 8, 10, 12):
    RECIPES[f"scaling-depth-{_d}"] = _recipe(
        "halftone-8ink", [50] * _d, SCALING_SAMPLES, SCALING_EPOCHS, "scaling", "gray",
        SCALING_VARIANTS,
    )  # fmt: skip
for _w in (100, 200, 300, 400):
    RECIPES[f"scaling-width-{_w}"] = _recipe(
        "halftone-8ink", [_w], SCALING_SAMPLES, SCALING_EPOCHS, "scaling", "gray",
        SCALING_VARIANTS,
    )  # fmt: skip


def fold_normalisation(net: NetworkDefinition, lo, span, mean, std, name: str) -> NetworkDefinition:
    r"""The network in original units, given one trained on :math:`u = (x - lo) / span` with
    outputs :math:`z` such that :math:`y = std \odot z + mean`."""
    layers = list(net.layers)
    first = layers[0]
    w = first.weight / span[None, :]
    layers[0] = AffineLayer(w, first.bias - w @ lo, first.activation)
    last = layers[-1]
    layers[-1] = AffineLayer(std[:, None] * last.weight, std * last.bias + mean, last.activation)
    return NetworkDefinition(tuple(layers), name=name)


def selection_targets(recipe: dict, sim, count: int = 2) -> np.ndarray:
    """Seeded targets the variants are timed on: mid-ramp grays or held-out simulations."""
    if recipe["targets"] == "gray":
        from nsmlib.physics.halftone import gray_ramp

        ramp = gray_ramp(sim, count=9)
        return ramp[[3, 6][:count]]
    return sim.simulate(sim.sample(count, seed=999))


def measure(net: NetworkDefinition, sim, targets: np.ndarray, time_limit: float) -> dict:
    from nsmlib.bounds import compute_bounds
    from nsmlib.problem import InverseProblem

    ibp = compute_bounds(net, sim.lower, sim.upper, "ibp")
    lp = compute_bounds(net, sim.lower, sim.upper, "lp", time_budget=20.0)
    solves = []
    for t in targets:
        r = InverseProblem(net, t, sim.lower, sim.upper, bounds=lp).solve(
            time_limit=time_limit, threads=1
        )
        solves.append(
            {
                "status": r.status,
                "seconds": round(r.seconds, 3),
                "gap": float(min(r.gap, 1.0)),
                "objective": float(r.objective),
            }
        )
    return {
        "unstable_ibp": ibp.unstable_per_layer(),
        "unstable_lp": lp.unstable_per_layer(),
        "lp_seconds": round(lp.seconds, 3),
        "solves": solves,
    }


def _speed_key(m: dict) -> tuple:
    """Inversion speed, deterministically: most targets certified within the limit, then fewest
    binaries (unstable ReLUs under LP bounds), then the smallest mean final gap.  Wall times are
    recorded but not compared, so the same seeds always ship the same variant."""
    certified = sum(s["status"] == "optimal" for s in m["solves"])
    gap = round(float(np.mean([s["gap"] for s in m["solves"]])), 3)
    return (-certified, sum(m["unstable_lp"]), gap)


def build(
    name: str,
    quick: bool = False,
    time_limit: float = 10.0,
    progress: bool = True,
    out_dir: Path | None = None,
    recipe: dict | None = None,
) -> dict:
    """Train, measure and select the variants of one recipe; write ``<out_dir>/<name>.*``.

    Parameters
    ----------
    quick
        A tenth of the samples and epochs (for tests and trying things out).
    time_limit
        Seconds per selection solve.
    out_dir
        Where to write (default: the shipped data folder).
    recipe
        A recipe to use instead of ``RECIPES[name]``.
    """
    import torch

    from nsmlib.physics import get

    torch.set_num_threads(1)
    r = recipe if recipe is not None else RECIPES[name]
    out_dir = Path(out_dir) if out_dir is not None else DATA
    sim = get(r["simulator"])
    seed = r.get("seed", 0)
    n_samples = r["samples"] // (10 if quick else 1)
    epochs = max(5, r["epochs"] // (10 if quick else 1))
    data = _Samples.draw(sim, n_samples, seed)
    targets = selection_targets(r, sim)
    results, nets, modules = [], {}, {}
    for variant in r.get("variants", list(VARIANTS)):
        opts = VARIANTS[variant]
        t1 = time.perf_counter()
        net, module = _train_variant(r, opts, data, sim, name, epochs, seed, progress)
        if module is not None:
            modules[variant] = module
        train_seconds = time.perf_counter() - t1
        row = _variant_row(variant, opts, net, data, train_seconds, sim, targets, time_limit)
        results.append(row)
        nets[variant] = net
        if progress:
            print(
                f"  {name} {variant:<10} val RMSE {row['val_rmse']:.4g}, unstable LP "
                f"{sum(row['unstable_lp'])}, solves {row['solves']}",
                flush=True,
            )
    best = _choose(results)
    net = nets[best["variant"]]
    _write_network(net, modules.get(best["variant"]) if modules else None, sim, out_dir, name)
    meta = {
        **_surrogate_meta(name, sim, r, net, bool(modules)),
        "train_rmse": best["train_rmse"],
        "val_rmse": best["val_rmse"],
        "output_std": float(data.Y_val.std()),
        "variant": best["variant"],
        "variants": results,
        "selection": {
            "rule": (
                f"among variants with val RMSE <= {ACCURACY_SLACK} x plain: most targets "
                "certified, then fewest unstable ReLUs under LP bounds, then smallest gap"
            ),
            "time_limit": time_limit,
            "targets": r["targets"],
        },
        "seed": seed,
        "samples": n_samples,
        "epochs": epochs,
        "simulation_seconds": round(data.sim_seconds, 1),
        "quick": quick,
        "rebuild": f"python -m nsmlib.surrogates.build {name}",
    }
    (out_dir / f"{name}.json").write_text(json.dumps(meta, indent=1) + "\n")
    return meta


@dataclass
class _Samples:
    r"""A recipe's seeded training and validation samples: ``X``, ``Y`` from the simulator,
    ``U = (X - lo) / span`` and ``Z = (Y - mean) / std`` for training, ``X_val``, ``Y_val``
    held out, and the seconds the training samples took to simulate."""

    X: np.ndarray
    Y: np.ndarray
    lo: np.ndarray
    span: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    U: np.ndarray
    Z: np.ndarray
    X_val: np.ndarray
    Y_val: np.ndarray
    sim_seconds: float

    @classmethod
    def draw(cls, sim, n_samples: int, seed: int) -> _Samples:
        t0 = time.perf_counter()
        X = sim.sample(n_samples, seed=seed)
        Y = sim.simulate(X)
        sim_seconds = time.perf_counter() - t0
        lo, span = sim.lower.astype(float), (sim.upper - sim.lower).astype(float)
        mean, std = Y.mean(axis=0), Y.std(axis=0) + 1e-12
        U, Z = (X - lo) / span, (Y - mean) / std
        X_val = sim.sample(max(500, n_samples // 10), seed=seed + 12345)
        Y_val = sim.simulate(X_val)
        return cls(X, Y, lo, span, mean, std, U, Z, X_val, Y_val, sim_seconds)


def _train_variant(
    r: dict,
    opts: dict,
    data: _Samples,
    sim,
    name: str,
    epochs: int,
    seed: int,
    progress: bool,
):
    """Train one variant: ``(network in the simulator's units, torch module or None)``; the
    module is the trained decoder of a convolutional recipe (``"architecture"``)."""
    if "architecture" in r:
        from nsmlib.surrogates.conv import Decoder, read_module, train_decoder

        module, _, _ = train_decoder(
            data.X, data.Y, sim.lower, sim.upper, Decoder.from_dict(r["architecture"]), epochs,
            seed=seed, name=name, progress=progress,
        )  # fmt: skip
        return read_module(module, sim.input_size, name), module
    from nsmlib.surrogates.training import train_mlp

    rep = train_mlp(
        data.U,
        data.Z,
        r["hidden"],
        epochs=epochs,
        seed=seed,
        name=name,
        progress=progress,
        box=(np.zeros(sim.input_size), np.ones(sim.input_size)),
        **opts,
    )
    return fold_normalisation(rep.network, data.lo, data.span, data.mean, data.std, name), None


def _variant_row(
    variant: str,
    opts: dict,
    net: NetworkDefinition,
    data: _Samples,
    train_seconds: float,
    sim,
    targets: np.ndarray,
    time_limit: float,
) -> dict:
    """One variant's line of the comparison: its fit and :func:`measure`'s numbers."""
    pred_tr = net.forward(data.X)
    val_rmse = float(np.sqrt(np.mean((net.forward(data.X_val) - data.Y_val) ** 2)))
    return {
        "variant": variant,
        "options": opts,
        "train_rmse": float(np.sqrt(np.mean((pred_tr - data.Y) ** 2))),
        "val_rmse": val_rmse,
        "train_seconds": round(train_seconds, 1),
        **measure(net, sim, targets, time_limit),
    }


def _choose(results: list[dict]) -> dict:
    """The variant to ship (:func:`_speed_key` among those within ``ACCURACY_SLACK`` of the
    plain fit's validation RMSE); marks every row ``accurate_enough`` and ``shipped``."""
    plain = next((x for x in results if x["variant"] == "plain"), results[0])
    ok = [x for x in results if x["val_rmse"] <= ACCURACY_SLACK * plain["val_rmse"]]
    best = min(ok, key=_speed_key)
    for x in results:
        x["accurate_enough"] = x in ok
        x["shipped"] = x is best
    return best


def _write_network(net: NetworkDefinition, module, sim, out_dir: Path, name: str) -> None:
    """``<name>.onnx`` (and ``<name>.pt`` for a dense net): a convolutional ``module`` ships
    as Conv nodes, since a dense ``.pt`` would hold their matrices."""
    from nsmlib.io.export import to_onnx, to_state_dict

    if module is not None:
        from nsmlib.io.export import module_to_onnx

        module_to_onnx(module, sim.input_size, out_dir / f"{name}.onnx")
    else:
        import torch

        torch.save(to_state_dict(net), out_dir / f"{name}.pt")
        to_onnx(net, out_dir / f"{name}.onnx")


def _surrogate_meta(name: str, sim, r: dict, net: NetworkDefinition, conv: bool) -> dict:
    """The metadata that describe the surrogate itself: the simulator's inputs and outputs, and
    the architecture."""
    return {
        "name": name,
        "description": sim.description,
        "domain": r["domain"],
        "simulator": r["simulator"],
        "input_names": list(sim.input_names),
        "input_units": list(sim.input_units),
        "input_lower": sim.lower.tolist(),
        "input_upper": sim.upper.tolist(),
        "constraints": sim.constraints,
        "output_name": sim.output_name,
        "output_axis": np.asarray(sim.output_axis, float).tolist(),
        "output_axis_name": sim.output_axis_name,
        "hidden": net.hidden_sizes if conv else r["hidden"],
        **({"architecture": r["architecture"]} if conv else {}),
    }


def write_report() -> None:
    """``REPORT.md``: accuracy and inversion difficulty of every shipped surrogate and variant."""
    from nsmlib import surrogates

    lines = [
        "# Shipped surrogates",
        "",
        "Written by `python -m nsmlib.surrogates.build`. Validation RMSE is against the simulator",
        "on seeded held-out designs; `std` is the spread of the outputs there. Unstable ReLUs",
        "are counted under interval (IBP) and LP bounds over the whole design box. Solves are",
        "seeded targets of the domain with a short time limit (one HiGHS thread).",
        "",
        "| surrogate | variant | val RMSE | RMSE / std | unstable IBP | unstable LP | solves "
        "(status, s) | shipped |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for n in surrogates.names():
        meta = json.loads((DATA / f"{n}.json").read_text())
        for v in meta.get("variants", []):
            solves = ", ".join(f"{s['status']} {s['seconds']:.1f}" for s in v["solves"])
            lines.append(
                f"| {n} | {v['variant']} | {v['val_rmse']:.3g} | "
                f"{v['val_rmse'] / meta['output_std']:.3f} | {sum(v['unstable_ibp'])} | "
                f"{sum(v['unstable_lp'])} | {solves} | {'yes' if v['shipped'] else ''} |"
            )
    REPORT.write_text("\n".join(lines) + "\n")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("names", nargs="*", default=sorted(RECIPES))
    p.add_argument("--quick", action="store_true", help="a tenth of the samples and epochs")
    p.add_argument("--time-limit", type=float, default=10.0, help="per selection solve")
    args = p.parse_args(argv)
    for n in args.names:
        meta = build(n, quick=args.quick, time_limit=args.time_limit)
        print(
            f"{n}: shipped {meta['variant']}, validation RMSE {meta['val_rmse']:.4g} "
            f"(output std {meta['output_std']:.3g})",
            flush=True,
        )
    write_report()


if __name__ == "__main__":
    main()
