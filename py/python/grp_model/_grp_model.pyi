"""Native bindings of grp_model (use the ``grp_model`` package, not this module)."""

from collections.abc import Callable
from os import PathLike
from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Grp",
    "Model",
    "config_resolve",
    "run_config_from_toml",
    "run_config_to_toml",
    "gradient_check",
    "simulate",
    "sample_initial_conditions",
    "demonstrations",
    "mechanical_energy",
    "kinematics",
    "train_run",
    "evaluate",
    "sweep_plan",
    "sweep_local",
    "sweep_cell",
    "modularity",
    "read_mcap_raw",
    "FEATURE_NAMES",
    "FEATURE_LABELS",
    "FEATURE_UNITS",
    "N_FEATURES",
    "DEFAULT_TRAIN_SEED",
    "DEFAULT_TEST_SEED",
    "__version__",
]

FEATURE_NAMES: list[str]
FEATURE_LABELS: list[str]
FEATURE_UNITS: list[str]
N_FEATURES: int
DEFAULT_TRAIN_SEED: int
DEFAULT_TEST_SEED: int
__version__: str

@final
class Grp:
    """One GRP model (grp-core): m layers of generator + responsibility predictor."""

    def __new__(cls, config: Any = None, *, seed: int | None = None) -> Grp: ...
    @staticmethod
    def train(
        inputs: Any,
        targets: Any,
        *,
        config: Any = None,
        seed: int | None = None,
        progress: Callable[[dict[str, Any]], Any] | None = None,
    ) -> tuple[Grp, list[dict[str, Any]]]:
        """Trains a fresh model on demonstration sequences, online, as grp-core's ``train``.

        Returns a tuple ``(model, history)``: the trained :class:`Grp` and one metrics dict per
        episode (``episode``, ``samples``, ``rmse``, ``rmse_reference``, ``gamma``,
        ``mean_responsibility``, ``mean_reference_responsibility``). Unpack it:
        ``model, history = Grp.train(x, y)``.
        """
    @staticmethod
    def load(path: str | PathLike[str]) -> Grp: ...
    @staticmethod
    def from_json(text: str) -> Grp: ...
    def save(self, path: str | PathLike[str]) -> None: ...
    def to_json(self) -> str: ...
    def predict(self, x: ArrayLike) -> Any: ...
    def predict_layers(self, x: ArrayLike) -> dict[str, Any]: ...
    def fit_report(self, inputs: Any, targets: Any) -> dict[str, Any]: ...
    def generator_weights(self, k: int) -> NDArray[np.float64]: ...
    def rp_weights(self, k: int) -> NDArray[np.float64]: ...
    @property
    def layers(self) -> int: ...
    @property
    def inputs(self) -> int: ...
    @property
    def config(self) -> Any: ...
    @property
    def gamma(self) -> float: ...
    @property
    def episodes_trained(self) -> int: ...
    @property
    def input_scale(self) -> NDArray[np.float64]: ...
    @property
    def target_scale(self) -> float: ...
    @property
    def content_hash(self) -> str: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __reduce__(self) -> tuple[Any, ...]: ...

@final
class Model:
    """A trained hip model and knee model with their scenario: the CLI's model.json."""

    def __new__(cls, hip: Grp, knee: Grp, *, scenario: Any = None) -> Model: ...
    @staticmethod
    def load(path: str | PathLike[str]) -> Model: ...
    @staticmethod
    def from_json(text: str) -> Model: ...
    def save(self, path: str | PathLike[str]) -> None: ...
    def to_json(self) -> str: ...
    def predict(self, x: ArrayLike) -> NDArray[np.float64]: ...
    @property
    def hip(self) -> Grp: ...
    @property
    def knee(self) -> Grp: ...
    @property
    def scenario(self) -> Any: ...
    @property
    def content_hash(self) -> str: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __reduce__(self) -> tuple[Any, ...]: ...

def config_resolve(kind: str, json: str) -> str: ...
def run_config_from_toml(text: str) -> str: ...
def run_config_to_toml(json: str) -> str: ...
def gradient_check(
    model: Grp, x: Any, target: Any, *, rule: str = "exact", h: Any = None
) -> dict[str, Any]: ...
def simulate(
    *,
    alpha_tgt_deg: Any,
    hip_velocity: Any,
    knee_velocity: Any,
    controller: Any = None,
    dt_s: Any = None,
    scenario: Any = None,
) -> dict[str, Any]: ...
def sample_initial_conditions(
    n: Any, *, seed: Any, scenario: Any = None
) -> list[Any]: ...
def demonstrations(
    scenario: Any = None, *, n: Any = None, seed: Any = None
) -> list[dict[str, Any]]: ...
def mechanical_energy(state: Any, *, plant: Any = None) -> Any: ...
def kinematics(state: Any, *, plant: Any = None) -> dict[str, Any]: ...
def train_run(run_json: str, progress: Any = None) -> dict[str, Any]: ...
def evaluate(model: Model, *, swings: Any = None, seed: Any = None) -> dict[str, Any]: ...
def sweep_plan(
    grid_json: str, base_json: str | None = None, episodes: int | None = None
) -> list[dict[str, Any]]: ...
def sweep_local(
    grid_json: str,
    base_json: str | None = None,
    episodes: int | None = None,
    threads: int | None = None,
) -> list[dict[str, Any]]: ...
def sweep_cell(
    grid_json: str,
    base_json: str | None,
    episodes: int | None,
    index: int,
    progress: Any = None,
    threads: int = 1,
) -> str: ...
def modularity(
    labels: Any, phases: Any, *, layers: int | None = None, min_steps: int = 10
) -> dict[str, Any]: ...
def read_mcap_raw(
    path: str | PathLike[str], topics: list[str] | None = None
) -> dict[str, tuple[NDArray[np.uint64], str]]: ...
