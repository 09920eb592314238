"""How much of the heading error each antenna stimulus corrects, per t_update and Kp, in a
finished sweep's analysed navigations:

    .venv/bin/python tools/turn_fraction.py out/SWEEP

The P-controller stimulates at f = clip(Kp |θ|, 10, 40) Hz, rounded to whole hertz
(``controllers.pcontroller``), so a stimulus whose frequency is inside the range tells the
heading error θ it was given for: |θ| = f / Kp (to ±0.5 / Kp degrees). Its turning angle in the
stimulated direction (the records' ``turning_angles_deg``, the heading change over the 0.6 s turn
window of the filtered trajectory) over that |θ| is the share of the error one stimulus took
back: above 1 it overshot. Prints, per cell, the stimuli used, the median share, and how many
overshot and how many took back less than half. Writes nothing.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from beetle_sim.experiments.protocol import KPS, T_UPDATES
from beetle_sim.experiments.sweep import load_finished
from beetle_sim.stimuli import ANTENNA_FREQUENCY_RANGE_HZ, turn_sign


def main() -> None:
    _, _, records = load_finished(Path(sys.argv[1]))
    low, high = ANTENNA_FREQUENCY_RANGE_HZ
    print("| t_update (s) | Kp | stimuli | median turn / heading error | over 1 | under 0.5 |")
    print("|---|---|---|---|---|---|")
    for t_update in T_UPDATES:
        for kp in KPS:
            shares = np.array(
                [
                    turn_sign(side) * angle / (f / kp)
                    for r in records
                    if r["kp"] == kp and r["t_update"] == t_update and not r["excluded"]
                    # the angles are the first onsets' (a last window past the trajectory is left out)
                    for side, f, angle in zip(
                        r["turn_sides"], r["frequencies_hz"], r["turning_angles_deg"], strict=False
                    )
                    if low < f < high
                ]
            )
            print(
                f"| {t_update} | {kp} | {len(shares)} | {np.median(shares):.2f} | {100 * np.mean(shares > 1):.1f} % "
                f"| {100 * np.mean(shares < 0.5):.1f} % |"
            )


if __name__ == "__main__":
    main()
