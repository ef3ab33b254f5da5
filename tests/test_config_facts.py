"""One source per config fact: the schemas are the dataclasses' fields and defaults, the group
files restate no default, dataset options are their loaders' defaults, docs/app.md's defaults
table is generated, one function finds conf/, and the testbed validates with hybridslam.checks.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
from pathlib import Path

import pytest
import yaml

import testbed
from hybridslam.datasets import DATASETS, MrclamOptions, load_mrclam
from testbed.app import config, defaults
from testbed.app.kinematic import EngineOptions
from testbed.app.noise import FilterNoiseOptions
from testbed.app.paths import conf_dir
from testbed.nav.navigator import NavigateConfig
from testbed.nav.planner import PlannerConfig
from testbed.sim.controller import ControllerConfig
from testbed.sim.faults import FaultConfig
from testbed.sim.odometry import NoiseConfig
from testbed.sim.robot import RobotConfig
from testbed.sim.sensor import SensorConfig
from testbed.sim.simulate import SimConfig

REPO = Path(__file__).resolve().parents[1]
CONF = conf_dir()
TESTBED = Path(testbed.__file__).resolve().parent
# group -> (schema, the dataclasses it is derived from)
GROUPS = {
    "robot": (config.RobotSchema, (RobotConfig,)),
    "sensor": (config.SensorSchema, (SensorConfig,)),
    "noise": (config.NoiseSchema, (NoiseConfig, FilterNoiseOptions)),
    "sim": (config.SimSchema, (SimConfig, EngineOptions)),
    "controller": (config.ControllerSchema, (ControllerConfig,)),
    "faults": (config.FaultsSchema, (FaultConfig,)),
    "planner": (config.PlannerSchema, (PlannerConfig,)),
    "task=navigate": (config.NavigateSchema, (NavigateConfig,)),
    **{f"dataset={n}": (config.DATASET_SCHEMAS[n], (c,)) for n, c in DATASETS.items()},
}


def _default(f):
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()


def _as_yaml(value):
    return list(value) if isinstance(value, tuple) else value


@pytest.mark.parametrize("group", GROUPS)
def test_schema_is_exactly_the_dataclass_fields_and_defaults(group):
    schema, classes = GROUPS[group]
    expected = {f.name: _as_yaml(_default(f)) for c in classes for f in dataclasses.fields(c)}
    got = {f.name: _default(f) for f in dataclasses.fields(schema) if f.name != "name"}
    assert got == expected
    # the defaults are the running instances' too (post_init normalisation changes nothing)
    for c in classes:
        inst = c()
        for f in dataclasses.fields(c):
            assert _as_yaml(getattr(inst, f.name)) == expected[f.name], f"{c.__name__}.{f.name}"


def test_every_dataset_loader_has_a_schema_and_a_group_file():
    assert set(config.DATASET_SCHEMAS) == set(DATASETS)
    files = {p.stem for p in (CONF / "dataset").glob("*.yaml")} - {"none"}
    assert files == set(DATASETS)
    for name, cls in DATASETS.items():
        fields = {f.name for f in dataclasses.fields(config.DATASET_SCHEMAS[name])}
        assert fields == {"name"} | {f.name for f in dataclasses.fields(cls)}


def _group_files():
    for group in ("robot", "sensor", "noise", "sim", "controller", "faults", "planner",
                  "dataset"):
        for path in sorted((CONF / group).glob("*.yaml")):
            yield group, path


@pytest.mark.parametrize("group,path", list(_group_files()), ids=lambda v: getattr(v, "name", v))
def test_group_files_state_only_what_differs_from_the_defaults(group, path):
    data = yaml.safe_load(path.read_text()) or {}
    data.pop("defaults", None)
    if group == "dataset":
        if path.stem == "none":
            assert data == {"name": "none"}
            return
        schema = config.DATASET_SCHEMAS[path.stem]
    else:
        schema = GROUPS[group][0]
    fields = {f.name: _default(f) for f in dataclasses.fields(schema)}
    assert set(data) <= set(fields), f"{path}: unknown keys {set(data) - set(fields)}"
    restated = {k: v for k, v in data.items() if v == fields[k]}
    assert not restated, f"{path} restates the default(s) {restated}"
    if path.stem in ("default", "none", "rrtstar") and group != "dataset":
        assert data == {}, f"{path} holds values; defaults live in the dataclass"


def test_config_yaml_holds_only_the_defaults_list_and_hydra():
    data = yaml.safe_load((CONF / "config.yaml").read_text())
    assert set(data) == {"defaults", "hydra"}
    groups = [next(iter(e)) for e in data["defaults"] if isinstance(e, dict)]
    assert "controller" in groups and all((CONF / g).is_dir() for g in groups)


def test_load_mrclam_defaults_are_the_options_dataclass():
    params = inspect.signature(load_mrclam).parameters
    opts = MrclamOptions()
    window = [f.name for f in dataclasses.fields(MrclamOptions)
              if f.name not in ("path", "dataset", "robot")]
    # invalid_readings is the app's policy (a top-level key), not an option of the dataset
    assert window == [p for p in params if p not in ("dataset_dir", "robot", "invalid_readings")]
    for name in window:
        assert params[name].default == getattr(opts, name), name


def test_docs_app_md_shows_the_generated_defaults_table():
    text = (REPO / "docs" / "app.md").read_text()
    block = text.split(defaults.BEGIN, 1)[1].split(defaults.END, 1)[0]
    assert block.strip() == defaults.defaults_markdown().strip(), (
        "docs/app.md's defaults are stale: python -m testbed.app.defaults docs/app.md")
    assert "| `speed` | `3.0` |" in block and "| `robot` | `1` |" in block


def test_readme_says_what_faults_harsh_injects():
    """README said 'a kidnapping' for faults=harsh, whose file sets none."""
    line = next(ln for ln in (REPO / "README.md").read_text().splitlines()
                if ln.startswith("hybridslam-run faults=harsh"))
    comment = line.split("#", 1)[1]
    keys = yaml.safe_load((CONF / "faults" / "harsh.yaml").read_text())
    keys.pop("defaults", None)
    harsh = FaultConfig(**keys)
    if harsh.kidnap_at_s is None:
        assert "no kidnapping" in comment and "a kidnapping" not in comment, comment
    else:
        assert "kidnapping" in comment and "no kidnapping" not in comment, comment


def _py_files():
    return sorted(TESTBED.rglob("*.py"))


def test_one_function_finds_the_config_tree():
    """Only testbed/app/paths.py spells the folder name ``conf``."""
    spelled = []
    for path in _py_files():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and node.value == "conf":
                spelled.append(path.relative_to(TESTBED).as_posix())
    assert sorted(set(spelled)) == ["app/paths.py"]


def test_the_testbed_validates_with_hybridslam_checks_only():
    assert not (TESTBED / "checks.py").exists() and not (TESTBED / "checks").exists()
    for path in _py_files():
        if path.name == "world_checks.py":
            continue  # the geometry of a world (collisions, clearances), not value checks
        tree = ast.parse(path.read_text())
        defs = [n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)
                and n.name.startswith(("check_", "_check", "_choice"))]
        assert not defs, f"{path} defines its own validators {defs}"


# --- the variant group ----------------------------------------------------------------------
def _stage_defaults(kind):
    from hybridslam.soft import stage_class

    return {f.name: _default(f) for f in dataclasses.fields(stage_class(kind).Options)}


@pytest.mark.parametrize("path", sorted((CONF / "variant").glob("*.yaml")), ids=lambda p: p.name)
def test_variant_files_state_only_what_differs_from_their_schema(path):
    data = yaml.safe_load(path.read_text())
    (schema_name,) = [d for d in data.pop("defaults") if d != "_self_"]
    kind = schema_name.removesuffix("_schema")
    assert data.get("kind", "particle_filter") == kind, f"{path}: kind and schema disagree"
    schema = config.VARIANT_SCHEMAS[kind]
    fields = {f.name: _default(f) for f in dataclasses.fields(schema)}
    assert set(data) <= set(fields), f"{path}: keys outside {schema.__name__}"
    restated = {k: v for k, v in data.items() if k not in ("kind", "name") and v == fields[k]}
    assert not restated, f"{path} restates the default(s) {restated}"
    for stage in data.get("stages", []):
        d = _stage_defaults(stage["kind"])
        # a stage named module:Class is labelled by its class name unless the file says
        again = {k: v for k, v in stage.items() if k != "kind" and d.get(k) == v
                 and not (k == "label" and ":" in stage["kind"])}
        assert not again, f"{path}: stage {stage['kind']} restates {again}"


def test_variant_schemas_are_filter_config_fields_and_baseline_options():
    from hybridslam.baselines.common import ASSOCIATION_KEYS, COMMON_KEYS
    from hybridslam.baselines.smoothing import SmoothingOptions
    from hybridslam.config import FilterConfig

    pf_schema = config.VARIANT_SCHEMAS["particle_filter"]
    pf = {f.name: _default(f) for f in dataclasses.fields(pf_schema)}
    filt = {f.name: _default(f) for f in dataclasses.fields(FilterConfig)}
    assert {k: v for k, v in pf.items() if k not in ("kind", "description")} == filt
    smooth = {f.name for f in dataclasses.fields(config.VARIANT_SCHEMAS["smoothing"])}
    assert smooth - {"kind", "description"} == (COMMON_KEYS & set(filt)) | {
        f.name for f in dataclasses.fields(SmoothingOptions)}
    ekf = {f.name for f in dataclasses.fields(config.VARIANT_SCHEMAS["ekf_slam"])}
    assert ekf - {"kind", "description"} == (COMMON_KEYS | ASSOCIATION_KEYS) & set(filt)
