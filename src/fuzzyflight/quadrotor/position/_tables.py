"""Table 2 of seed 000 side by side with our measurements (CLI output and report)."""

from __future__ import annotations

import pandas as pd


#: Seed 000, Table 2 ("Quantitative comparison of disturbance-rejection performance under payload
#: variation", 2 kg applied at 30 s, removed at 40 s), as printed.
PAPER_TABLE2 = {
    "settling time": {"smc": 3.6, "flc": 5.8, "aflc": 4.1, "afflc": 2.6},
    "peak overshoot": {"smc": 0.18, "flc": 0.32, "aflc": 0.23, "afflc": 0.14},
    "RMS tracking error": {"smc": 0.042, "flc": 0.071, "aflc": 0.049, "afflc": 0.023},
    "rotor speed ripple": {"smc": "> 20", "flc": 8.0, "aflc": 5.0, "afflc": "< 3"},
}

#: Which of our metrics stands for each row (definitions in docs/quadrotor.md).
ROWS = [
    ("settling time", "s", "settling_time_payload_z"),
    ("peak overshoot", "m", "peak_deviation_payload_z"),
    ("RMS tracking error", "m", "rmse_3d"),
    ("rotor speed ripple", "rad/s", "rotor_ripple"),
]
EXTRA = [
    ("Ts start (3-D)", "s", "settling_time"),
    ("OS start (x, z)", "m", "overshoot"),
    ("m̂ settling, on", "s", "mass_settling_on"),
    ("m̂ settling, off", "s", "mass_settling_off"),
]


def table2(result) -> pd.DataFrame | None:
    """Table 2 rows (ours next to the paper's) for the controllers of ``result``; ``None`` if the
    scenario lacks the payload metrics."""
    have = set(result.metrics.metric)
    if not all(m in have for _, _, m in ROWS):
        return None
    ctrls = list(result.trajectories)
    rows = []
    for label, unit, metric in ROWS + EXTRA:
        if metric not in have:
            continue
        row = {"metric": label, "unit": unit}
        for c in ctrls:
            try:
                row[c] = result.value(c, metric)
            except KeyError:
                row[c] = float("nan")
            if label in PAPER_TABLE2:
                row[f"{c} paper"] = PAPER_TABLE2[label].get(c, "")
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
    return {} if t is None else {"Table 2 (seed 000): payload disturbance, ours vs paper": t}
