"""Evrard collapse: a cold self-gravitating gas sphere (M = R = G = 1, ρ ∝ 1/r,
u = 0.05 GM/R, γ = 5/3), its kinetic, potential, thermal and total energies
through maximum compression.

    python validation/evrard.py [--size tiny|quick|full] [--out DIR]
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from common import Report, arguments, gas_snapshot, plt

from protodisk import Simulation, units
from protodisk.reference import evrard_sphere

PARTICLES = {"tiny": 1000, "quick": 10_000, "full": 100_000}


def main(argv: list[str] | None = None) -> Path:
    args = arguments(__doc__.splitlines()[0], argv)
    n = PARTICLES[args.size]
    report = Report("evrard", "Evrard collapse", args.size, args.out)
    snapshot = gas_snapshot(evrard_sphere(n), np.full(n, 1.0 / n), np.full(n, 0.05), 5 / 3, 0.02)
    config = {
        "physics": {"eos": "adiabatic", "self_gravity": True, "n_neighbours": 40, "mu": 2.0},
        "numerics": {"base_step_years": units.code_to_years(0.05)},
        "output": {"snapshot_every_years": 1e9},
    }
    with tempfile.TemporaryDirectory() as run_dir:
        sim = Simulation(snapshot, config, run_dir=Path(run_dir), threads=args.threads)
        sim.run(units.code_to_years(3.0), progress=False)
        table = sim.diagnostics()
    t = table["time_years"].to_numpy() * 2 * np.pi
    scale = 1 / (2 * np.pi) ** 2  # Msun AU² yr⁻² back to code units (G M²/R)
    parts = {k: table[k].to_numpy() * scale for k in ("kinetic", "potential", "thermal")}
    total = table["total_energy"].to_numpy() * scale
    drift = np.abs(total / total[0] - 1)
    through = t <= t[np.argmax(parts["thermal"])] + 0.2
    report.text(
        f"{n} particles, softening 0.02, 40 neighbours, θ = 0.7, block steps (base step 0.05); "
        "energies in units of G M²/R against time in sqrt(R³/GM)."
    )
    report.number("total energy after the first base step", total[0], reference="−0.617 at t = 0")
    report.number("time of maximum compression", t[np.argmax(parts["thermal"])], reference="≈ 1.1")
    report.number("peak thermal energy", parts["thermal"].max(), reference="≈ 1.5 (Evrard 1988)")
    report.number("largest |ΔE/E| through maximum compression", drift[through].max())
    report.number("largest |ΔE/E| to t = 3", drift.max())
    figure, axes = plt.subplots(figsize=(6.4, 4.4))
    for name, values in parts.items():
        axes.plot(t, values, label=name)
    axes.plot(t, total, "k", label="total")
    axes.set_xlabel("t [sqrt(R³/GM)]")
    axes.set_ylabel("energy [GM²/R]")
    axes.legend()
    report.figure(figure, "energies", "Evrard collapse: energies against time")
    return report.write("python validation/evrard.py")


if __name__ == "__main__":
    print(main())
