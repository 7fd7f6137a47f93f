"""grp_model: the GRP learner of Li & Dai and its swing-leg simulator, from Python.

The wheel exposes the project's Rust crates (``swingleg-sim``, ``grp-core`` and the jobs the
``grp`` CLI runs, ``grp-jobs``) with numpy arrays, so that Python and the ``grp`` command line run the same code:

- :func:`simulate` one swing with the target controller, a trained :class:`Model` or any
  Python callable; :func:`demonstrations`, :func:`sample_initial_conditions`,
  :func:`mechanical_energy`, :func:`kinematics`;
- :func:`fit`: GRP on anyone's demonstrations (any system, raw observations, J action
  dimensions) → :class:`FitResult` with a :class:`FitModel`; :class:`Policy`, the stateful
  controller of a fitted model or of a :class:`Model` (``model.policy()``), stepped one
  observation at a time;
- :class:`Grp` (one GRP model: train, predict per sample and per layer, save/load the model
  file) and :class:`Model` (the hip + knee pair of model.json);
- :func:`train` and :func:`evaluate`, doing what ``grp train`` and ``grp eval`` do, and
  :func:`choose_switches`, the closed-loop switch choice of ``grp train`` on a trained pair;
  :func:`sweep`, what ``grp sweep`` does (here or as Ray tasks), and
  :func:`grp_model.tune.trainable` for Ray Tune (the ``ray`` extra);
- :func:`read_mcap` for the CLI's logs (numpy columns, DataFrames with pandas or polars);
  :func:`gradient_check`;
- ``grp_model.envs`` (with gymnasium installed): the Gymnasium environment
  ``grp_model/SwingLeg-v0`` and its vectorised version;
- the config types :class:`ScenarioConfig`, :class:`PlantParams`, :class:`ControllerGains`,
  :class:`GrpConfig`, :class:`SwitchChoice`, :class:`RunConfig`; the disturbance of the scored
  swings :class:`DisturbanceConfig` (:class:`PushConfig`, :class:`NoiseConfig`,
  :class:`PlantScale`) and :class:`DemonstrationConfig`;
- one base exception, :class:`GrpError`, with subclasses.

Units are SI with angles in radians, except where a name ends in ``_deg``.
"""

from __future__ import annotations

from ._errors import (
    ConfigError,
    GrpError,
    InputError,
    McapError,
    ModelFileError,
    NonFiniteError,
    ShapeError,
    SimulationError,
    TrainingError,
)
from ._grp_model import (
    DEFAULT_TEST_SEED,
    DEFAULT_TRAIN_SEED,
    FEATURE_LABELS,
    FEATURE_NAMES,
    FEATURE_UNITS,
    N_FEATURES,
    FitModel,
    Grp,
    Model,
    Policy,
    __version__,
)
from ._config import (
    DEFAULT,
    ControllerGains,
    GrpConfig,
    PlantParams,
    RunConfig,
    ScenarioConfig,
    SwitchChoice,
    DisturbanceConfig,
    PushConfig,
    NoiseConfig,
    PlantScale,
    DemonstrationConfig,
    FitConfig,
)
from ._fit import FitResult, episode_return, fit
from ._api import (
    InitialCondition,
    Swing,
    TrainResult,
    choose_switches,
    demonstrations,
    evaluate,
    gradient_check,
    modularity,
    kinematics,
    mechanical_energy,
    sample_initial_conditions,
    simulate,
    train,
)
from ._mcap import McapLog, McapTopic, read_mcap
from ._sweep import sweep

__all__ = [
    "ConfigError",
    "ControllerGains",
    "DEFAULT",
    "DEFAULT_TEST_SEED",
    "DEFAULT_TRAIN_SEED",
    "FEATURE_LABELS",
    "FEATURE_NAMES",
    "FEATURE_UNITS",
    "Grp",
    "GrpConfig",
    "GrpError",
    "InitialCondition",
    "InputError",
    "McapError",
    "McapLog",
    "McapTopic",
    "Model",
    "ModelFileError",
    "N_FEATURES",
    "NonFiniteError",
    "PlantParams",
    "RunConfig",
    "ScenarioConfig",
    "ShapeError",
    "SimulationError",
    "Swing",
    "SwitchChoice",
    "DisturbanceConfig",
    "PushConfig",
    "NoiseConfig",
    "PlantScale",
    "DemonstrationConfig",
    "FitConfig",
    "FitModel",
    "FitResult",
    "Policy",
    "episode_return",
    "fit",
    "TrainResult",
    "TrainingError",
    "__version__",
    "choose_switches",
    "demonstrations",
    "evaluate",
    "gradient_check",
    "kinematics",
    "mechanical_energy",
    "modularity",
    "read_mcap",
    "sample_initial_conditions",
    "simulate",
    "sweep",
    "train",
]
