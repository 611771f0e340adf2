"""Every study script, every example and the README's Library snippet run, at tiny sizes."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
ROOT = Path(__file__).resolve().parents[1]

#: tiny keyword arguments for each script's main()
TINY = {
    "studies/02_virtual_temperature_doe.py": {"n_cycles": 2},
    "studies/03_wear_monte_carlo.py": {"n_samples": 50, "conv_sizes": (50, 100), "conv_rep": 3,
                                       "is_engagements": 50, "plain_n": 2000, "is_n": 200},
    "studies/04_filters.py": {"n_runs": 2, "n_particles": 200, "checkpoints": (25, 50)},
    "studies/05_forecast.py": {"n_particles": 300, "n_samples": 300},
    "studies/06_real_data.py": {"n_particles": 200, "n_samples": 200,
                                "prediction_fractions": (0.5,)},
    "studies/07_calibration.py": {"n_runs": 1, "n_particles": 100, "training_units": 1,
                                  "methods": ("dxs_stroke", "kf"), "worlds": ("realistic",)},
    "examples/custom_model.py": {"n_units": 5, "n_samples": 200},
    "examples/custom_method.py": {"n_runs": 1, "n_samples": 200},
}


def _load(rel: str):
    spec = importlib.util.spec_from_file_location(Path(rel).stem.replace("-", "_"), ROOT / rel)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_script_has_tiny_arguments():
    scripts = {str(p.relative_to(ROOT)) for d in ("studies", "examples")
               for p in (ROOT / d).glob("*.py")}
    assert scripts == set(TINY), scripts ^ set(TINY)
    for rel in scripts:
        if rel.startswith("studies/"):
            assert re.match(r"studies/\d\d_\w+\.py$", rel), rel


@pytest.mark.parametrize("rel", sorted(TINY))
def test_script_runs(rel, tmp_path, monkeypatch, request):
    mod = _load(rel)
    kw = dict(TINY[rel])
    params = mod.main.__code__.co_varnames[:mod.main.__code__.co_argcount
                                           + mod.main.__code__.co_kwonlyargcount]
    if "out_dir" in params:
        kw["out_dir"] = tmp_path / "out"
    if rel.endswith("06_real_data.py"):
        kw["data_dir"] = request.getfixturevalue("real_data")
        kw["configs"] = mod.CONFIGS[:1]
        kw["workers"] = 1
    monkeypatch.chdir(tmp_path)
    result = mod.main(**kw)
    assert result is not None
    if "out_dir" in kw:
        assert any((tmp_path / "out").rglob("*")), "the script wrote nothing"


def test_readme_library_snippet_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    lib = text.split("## Library", 1)[1].split("\n## ", 1)[0]
    code = re.findall(r"```python\n(.+?)\n```", lib, flags=re.S)
    assert code, "no python block in the README's Library section"
    monkeypatch.chdir(tmp_path)
    exec(compile(code[0], "README.md", "exec"), {"__name__": "readme"})  # noqa: S102
