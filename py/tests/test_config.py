"""Config types: defaults from the crates, validation, immutability, pickling, TOML."""

from __future__ import annotations

import importlib.util
import json
import pickle
from pathlib import Path
from types import ModuleType

import pytest

import grp_model
from grp_model import _grp_model as native
from grp_model import (
    ControllerGains,
    DemonstrationConfig,
    DisturbanceConfig,
    GrpConfig,
    NoiseConfig,
    PlantScale,
    PushConfig,
    PlantParams,
    RunConfig,
    ScenarioConfig,
    SwitchChoice,
)

CLASSES = [
    PlantParams, ControllerGains, PushConfig, NoiseConfig, PlantScale, DisturbanceConfig,
    ScenarioConfig, GrpConfig, SwitchChoice, DemonstrationConfig, RunConfig,
]


@pytest.mark.parametrize("cls", CLASSES)
def test_defaults_and_fields_mirror_the_rust_struct(cls: type) -> None:
    rust = json.loads(native.config_resolve(cls._kind, "{}"))
    assert cls().to_dict() == rust
    props = {k for k, v in vars(cls).items() if isinstance(v, property)}
    assert props == {"lambda_" if k == "lambda" else k for k in rust}


def test_defaults() -> None:
    sc = ScenarioConfig()
    assert sc.dt_s == 0.001 and sc.test_swings == 20 and sc.train_seed == grp_model.DEFAULT_TRAIN_SEED
    assert sc.alpha_tgt_range_deg == (50.0, 85.0)
    assert sc.plant == PlantParams() and sc.gains.kp == 110.0
    run = RunConfig()
    assert run.seed == 1 and run.hip.layers == 6 and run.knee.layers == 6
    g = GrpConfig()
    assert g.lambda_ == 1e-7 and g.gamma_max is None and g.gradient == "exact"
    assert g.reference == "segments" and g.responsibility == "latched"
    old = GrpConfig.per_step()
    assert old.reference == "per_step" and old.responsibility == "softmax" and old.mu == 3e-4


def test_construction_and_replace() -> None:
    sc = ScenarioConfig(dt_s=0.002, plant={"thigh_mass_kg": 8.0})
    assert sc.dt_s == 0.002 and sc.plant.thigh_mass_kg == 8.0 and sc.plant.shank_mass_kg == 4.3
    sc2 = sc.replace(test_swings=5)
    assert sc2.test_swings == 5 and sc2.dt_s == 0.002 and sc.test_swings == 20
    g = GrpConfig(lambda_=1e-6, gamma_max=5.0, responsibility="softmax")
    assert g.lambda_ == 1e-6 and g.to_dict()["lambda"] == 1e-6
    assert GrpConfig.from_dict(g.to_dict()) == g
    assert GrpConfig(**{"lambda": 1e-6, "gamma_max": 5.0, "responsibility": "softmax"}) == g


def test_immutable_hashable_comparable() -> None:
    sc = ScenarioConfig()
    with pytest.raises(AttributeError, match="replace"):
        sc.dt_s = 0.5  # type: ignore[misc]
    assert sc == ScenarioConfig() and hash(sc) == hash(ScenarioConfig())
    assert sc != ScenarioConfig(dt_s=0.002)
    assert sc != PlantParams()


@pytest.mark.parametrize("cls", CLASSES)
def test_repr_round_trips_and_pickles(cls: type) -> None:
    obj = cls()
    ns = {c.__name__: c for c in CLASSES}
    assert eval(repr(obj), ns) == obj
    assert pickle.loads(pickle.dumps(obj)) == obj
    assert cls.from_json(obj.to_json()) == obj


def test_unknown_keys_name_the_key_and_the_valid_ones() -> None:
    with pytest.raises(grp_model.ConfigError, match="unknown field `dt`.*dt_s"):
        ScenarioConfig.from_dict({"dt": 0.01})
    with pytest.raises(grp_model.ConfigError, match="unknown field `mass`"):
        ScenarioConfig(plant={"mass": 1.0})
    with pytest.raises(TypeError):
        PlantParams(mass=1.0)  # type: ignore[call-arg]


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: ScenarioConfig(dt_s="fast"), "dt_s"),
        (lambda: ScenarioConfig(dt_s=float("nan")), "dt_s"),
        (lambda: ScenarioConfig(dt_s=-1.0), "dt_s"),
        (lambda: ScenarioConfig(train_swings=-1), "train_swings"),
        (lambda: ScenarioConfig(train_seed=2**64), "train_seed"),
        (lambda: ScenarioConfig(alpha_tgt_range_deg=(90.0, 200.0)), "alpha_tgt_range_deg"),
        (lambda: ScenarioConfig(hip_velocity_range_rad_s=(1.0,)), "hip_velocity_range_rad_s"),
        (lambda: ScenarioConfig(plant={"thigh_mass_kg": 0.0}), "thigh_mass_kg"),
        (lambda: ScenarioConfig(plant=3), "plant"),
        (lambda: PlantParams(gravity_m_s2=True), "gravity_m_s2"),
        # Issue 14: physically meaningless values, refused by name.
        (lambda: PlantParams(gravity_m_s2=1e30), "gravity_m_s2"),
        (lambda: ControllerGains(kp=1e300), "kp"),
        (
            lambda: ScenarioConfig(hip_velocity_range_rad_s=(-1e300, 1e300)),
            "hip_velocity_range_rad_s",
        ),
        (lambda: ControllerGains(kp=-1.0), "kp"),
        (lambda: ScenarioConfig(gains={"clearance_m": 2.0}), "clearance_m"),
        (lambda: GrpConfig(layers=0), "layers"),
        (lambda: GrpConfig(gradient="approx"), "gradient"),
        (lambda: GrpConfig(mu=float("inf")), "mu"),
        (lambda: GrpConfig(layers=2, init_std=0.0), "init_std"),
        (lambda: RunConfig(seed=-1), "seed"),
        (lambda: RunConfig(knee={"episodes": "many"}), "episodes"),
        (lambda: ScenarioConfig(dt_s=object()), "dt_s"),
        (lambda: ScenarioConfig(validation_seed=20240001), "validation_seed"),
        (lambda: ScenarioConfig(test_seed=5, validation_seed=5), "validation_seed"),
    ],
)
def test_bad_values_name_the_field(make: object, field: str) -> None:
    with pytest.raises(grp_model.ConfigError) as e:
        make()  # type: ignore[operator]
    assert field in str(e.value)
    assert isinstance(e.value, ValueError)


def test_toml_round_trip() -> None:
    cfg = RunConfig(seed=9, shared_segments=False, knee={"layers": 5, "gamma_max": 50.0})
    text = cfg.to_toml()
    assert "[knee]" in text and "layers = 5" in text and "shared_segments = false" in text
    assert RunConfig.from_toml(text) == cfg
    with pytest.raises(grp_model.ConfigError, match="bogus"):
        RunConfig.from_toml("bogus = 1\n")
    with pytest.raises(grp_model.ConfigError):
        RunConfig.from_toml("[knee]\nlayers = 0\n")


def test_from_json_errors() -> None:
    with pytest.raises(grp_model.ConfigError):
        ScenarioConfig.from_json("{not json")
    with pytest.raises(grp_model.ConfigError):
        ScenarioConfig.from_json("[1, 2]")


def test_the_validation_set_is_part_of_the_scenario() -> None:
    sc = ScenarioConfig()
    assert (sc.validation_swings, sc.validation_seed) == (20, 20240004)
    assert len({sc.train_seed, sc.test_seed, sc.validation_seed}) == 3
    other = ScenarioConfig(validation_swings=5, validation_seed=11)
    assert (other.validation_swings, other.validation_seed) == (5, 11)
    assert ScenarioConfig.from_json(other.to_json()) == other


PY_DIR = Path(__file__).resolve().parent.parent


def _generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location("generate_config", PY_DIR / "generate_config.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_checked_in_config_module_is_what_the_generator_emits() -> None:
    checked_in = (PY_DIR / "python" / "grp_model" / "_config.py").read_text(encoding="utf-8")
    assert _generator().render(native) == checked_in, (
        "py/python/grp_model/_config.py differs from the Rust structs: rebuild the wheel and "
        "run python py/generate_config.py"
    )


@pytest.mark.parametrize("cls", CLASSES)
def test_every_field_has_the_rust_doc_and_type(cls: type) -> None:
    schema = json.loads(native.config_schema(cls._kind))
    assert cls.__name__ == schema["title"]
    for name, prop in schema["properties"].items():
        py_name = "lambda_" if name == "lambda" else name
        doc = getattr(cls, py_name).__doc__
        first_words = " ".join(prop["description"].split()[:4]).replace("`", "``")
        assert " ".join(doc.split()).startswith(first_words), (name, doc)
        value = getattr(cls(), py_name)
        kind = prop.get("type")
        if kind == "number":
            assert isinstance(value, float), name
        elif kind == "integer":
            assert isinstance(value, int) and not isinstance(value, bool), name
        elif kind == "array":
            assert isinstance(value, tuple) and len(value) == prop["maxItems"], name


def test_a_renamed_field_reads_and_replaces_by_its_python_name() -> None:
    g = GrpConfig().replace(lambda_=1e-5)
    assert g.lambda_ == 1e-5 and g.to_dict()["lambda"] == 1e-5
    assert GrpConfig.from_dict({"lambda_": 1e-5}) == g == GrpConfig.from_dict({"lambda": 1e-5})
    assert "lambda_=1e-05" in repr(g)


def test_the_named_recipes_are_the_crates() -> None:
    assert GrpConfig.per_step().to_dict() == json.loads(native.grp_config_recipe("per_step"))
    assert GrpConfig.paper().to_dict() == json.loads(native.grp_config_recipe("paper"))
    p = GrpConfig.paper(gradient="paper", lambda_=0.0)
    assert (p.gradient, p.lambda_, p.responsibility) == ("paper", 0.0, "sigmoid")
    assert GrpConfig.per_step().merge_tolerance == 0.0
    with pytest.raises(grp_model.ConfigError, match="unknown recipe"):
        native.grp_config_recipe("best")


def test_errors_name_the_dotted_path_of_the_field() -> None:
    with pytest.raises(grp_model.ConfigError, match=r"field `knee\.mu`: invalid type: string"):
        native.config_resolve("run", '{"knee": {"mu": "fast"}}')
    with pytest.raises(grp_model.ConfigError, match=r"field `scenario\.plant\.thigh_mass_kg`"):
        native.config_resolve("run", '{"scenario": {"plant": {"thigh_mass_kg": true}}}')
    with pytest.raises(grp_model.ConfigError, match=r"field `hip_velocity_range_rad_s\[1\]`"):
        native.config_resolve("scenario", '{"hip_velocity_range_rad_s": [1.0, "x"]}')
    with pytest.raises(grp_model.ConfigError, match=r"line 2, column 6, key `knee\.mu`"):
        RunConfig.from_toml('[knee]\nmu = "fast"\n')
