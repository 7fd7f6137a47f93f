"""One swing with the target controller and one with a hand-written Python PD controller.

Run: python py/examples/simulate_swing.py
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

import grp_model

ALPHA_TGT_DEG = 70.0


def pd(state: NDArray[np.float64], features: NDArray[np.float64]) -> tuple[float, float]:
    """Drives the leg angle α towards the target and keeps the knee slightly flexed."""
    # features: [(α−α_tgt)⁺, (α−α_tgt)⁻, Φ_h, Φ̇_h⁺, Φ̇_h⁻, Φ_k, Φ̇_k⁺, Φ̇_k⁻]
    d_alpha = features[0] - features[1]
    hip_rate = state[2]
    knee, knee_rate = state[1], state[3]
    tau_h = -110.0 * d_alpha - 8.5 * hip_rate
    tau_k = 60.0 * (np.radians(170.0) - knee) - 4.0 * knee_rate
    return float(tau_h), float(tau_k)


def main() -> None:
    ic: grp_model.InitialCondition = {
        "alpha_tgt_deg": ALPHA_TGT_DEG,
        "hip_velocity": -2.0,
        "knee_velocity": -4.0,
    }
    target = grp_model.simulate(**ic)
    mine = grp_model.simulate(**ic, controller=pd)
    err = "-" if mine.error_deg is None else f"{mine.error_deg:.2f}°"
    print(
        f"target: {target.outcome}, error {target.error_deg:.2f}°; "
        f"python PD: {mine.outcome}, error {err} after {mine.t_end_s:.3f} s"
    )


if __name__ == "__main__":
    main()
