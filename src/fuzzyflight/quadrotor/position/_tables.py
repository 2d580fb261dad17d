"""Table 2 of seed 000 side by side with our measurements (CLI output and report).

Each of our cells is the value of the run's seed, or, when the run has several noise seeds
(``fuzzyflight run --noise-seeds N``), the median over the seeds with its range ``[min, max]``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: Seed 000, Table 2 ("Quantitative comparison of disturbance-rejection performance under payload
#: variation", 2 kg applied at 30 s, removed at 40 s), as printed. The paper's FLC is its
#: "classical fuzzy linearization control" (our ``flc``); its SMC is a generic sliding mode.
PAPER_TABLE2 = {
    "settling time": {"smc": 3.6, "smc-sign": 3.6, "flc": 5.8, "aflc": 4.1, "afflc": 2.6},
    "peak overshoot": {"smc": 0.18, "smc-sign": 0.18, "flc": 0.32, "aflc": 0.23, "afflc": 0.14},
    "RMS tracking error": {"smc": 0.042, "smc-sign": 0.042, "flc": 0.071, "aflc": 0.049, "afflc": 0.023},
    "rotor speed ripple": {"smc": "> 20", "smc-sign": "> 20", "flc": 8.0, "aflc": 5.0, "afflc": "< 3"},
}

#: Which of our metrics stands for each row (definitions in docs/quadrotor.md). The paper's one
#: RMS row is shown for every window (the paper does not say which window it used).
ROWS = [
    ("settling time", "s", "settling_time_payload_z", "settling time"),
    ("peak overshoot", "m", "peak_deviation_payload_z", "peak overshoot"),
    ("RMS tracking error (whole run)", "m", "rmse_3d", "RMS tracking error"),
    ("RMS tracking error (t ≥ 5 s)", "m", "rmse_3d_t5", "RMS tracking error"),
    ("RMS tracking error (30–40 s)", "m", "rmse_3d_payload", "RMS tracking error"),
    ("RMS tracking error (30–45 s)", "m", "rmse_3d_payload45", "RMS tracking error"),
    ("rotor speed ripple (high-pass RMS)", "rad/s", "rotor_ripple", "rotor speed ripple"),
    ("rotor speed ripple (peak-to-peak)", "rad/s", "rotor_ripple_ptp", "rotor speed ripple"),
]
REQUIRED = ("settling_time_payload_z", "peak_deviation_payload_z", "rmse_3d", "rotor_ripple")
EXTRA = [
    ("Ts start (3-D)", "s", "settling_time"),
    ("OS start (x, z)", "m", "overshoot"),
    ("m̂ settling, on", "s", "mass_settling_on"),
    ("m̂ settling, off", "s", "mass_settling_off"),
    ("m̂ std, 20–30 s", "kg", "m_hat_std"),
]


def _seed_values(result) -> dict[tuple[str, str], np.ndarray]:
    """``{(controller, metric): values over the noise seeds}`` (grouped once: selecting each
    cell from the long table compared its 1440 strings twice per cell)."""
    sm = result.seed_metrics
    if sm is None or sm.empty:
        return {}
    return {k: g.to_numpy(dtype=float) for k, g in sm.groupby(["controller", "metric"], sort=False).value}


def _cell(result, seeds: dict, controller: str, metric: str):
    v = seeds.get((controller, metric), np.zeros(0))
    ok = v[~np.isnan(v)]  # NaN: a failed run (its seed's metrics are empty)
    if v.size > 1 and ok.size:
        cell = f"{np.median(ok):.4g} [{np.min(ok):.4g}, {np.max(ok):.4g}]"
        return cell if ok.size == v.size else f"{cell} ({v.size - ok.size} of {v.size} seeds failed)"
    if v.size > 1:
        return float("nan")
    try:
        return result.value(controller, metric)
    except KeyError:
        return float("nan")


def table2(result) -> pd.DataFrame | None:
    """Table 2 rows (ours next to the paper's) for the controllers of ``result``; ``None`` if the
    scenario lacks the payload metrics. With several noise seeds a cell reads
    ``median [min, max]`` over the seeds."""
    have = set(result.metrics.metric)
    if not all(m in have for m in REQUIRED):
        return None
    ctrls = list(result.trajectories)
    seeds = _seed_values(result)
    rows = []
    for label, unit, metric, paper_row in ROWS + [(a, b, c, None) for a, b, c in EXTRA]:
        if metric not in have:
            continue
        row = {"metric": label, "unit": unit}
        for c in ctrls:
            row[c] = _cell(result, seeds, c, metric)
            if paper_row is not None:
                row[f"{c} paper"] = PAPER_TABLE2[paper_row].get(c, "")
        rows.append(row)
    cols = ["metric", "unit"] + [x for c in ctrls for x in (c, f"{c} paper")]
    df = pd.DataFrame(rows).reindex(columns=cols).astype(object).fillna("")
    # settling times of 0 and ∞ are valid values that need a note (see fuzzyflight.report.tables)
    settling = {"settling time", "Ts start (3-D)", "m̂ settling, on", "m̂ settling, off"}
    notes = []
    for i, row in df.iterrows():
        for c in ctrls if row["metric"] in settling else ():
            if row[c] == 0:
                notes.append((i, c, "0: never left the ±0.05 band (m̂: ±5 %) in this window"))
            elif row[c] == float("inf"):
                notes.append((i, c, "∞: did not settle in the band within this window"))
    df.attrs["notes"] = notes
    return df


def tables(result) -> dict[str, pd.DataFrame]:
    t = table2(result)
    return {} if t is None else {f"Table 2 (seed 000): payload disturbance on {result.scenario.name}, ours vs paper": t}
