"""Python controllers in the loop: zero torque is the passive swing (energy is conserved),
and replaying the target controller's torques reproduces its swing exactly.

Run: python py/examples/custom_controller.py
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

import grp_model


def main() -> None:
    ic: grp_model.InitialCondition = {
        "alpha_tgt_deg": 60.0,
        "hip_velocity": -1.0,
        "knee_velocity": -3.0,
    }

    def passive(state: NDArray[np.float64], features: NDArray[np.float64]) -> tuple[float, float]:
        return (0.0, 0.0)

    sw = grp_model.simulate(**ic, controller=passive)
    energy = np.asarray(grp_model.mechanical_energy(sw.state))
    drift = float(np.max(np.abs(energy - energy[0])))

    target = grp_model.simulate(**ic)
    torques = iter(target.torque)
    replay = grp_model.simulate(**ic, controller=lambda s, x: next(torques))
    same = np.array_equal(replay.state, target.state)
    print(
        f"passive swing: energy drift {drift:.2e} J over {len(sw)} steps; "
        f"replayed target: {'identical' if same else 'DIFFERENT'}"
    )


if __name__ == "__main__":
    main()
