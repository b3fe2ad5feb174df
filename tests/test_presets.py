"""Presets (aeolian.presets): a scene's `preset:` key sets the preset's keys before validation."""

import pytest
import yaml

from aeolian.presets import PRESETS, apply
from aeolian.scene import EXAMPLES, Scene, example_path, resolve


def _get(scene, key):
    node = scene
    for part in key.split("."):
        node = getattr(node, part)
    return node


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_sets_its_keys_on_every_example(name):
    for example in EXAMPLES:
        sc = resolve(example).with_overrides([f"preset={name}"])
        assert sc.preset == name
        for item in PRESETS[name]:
            key, value = item.split("=", 1)
            assert _get(sc, key) == yaml.safe_load(value), (example, key)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_in_a_file_wins_over_the_file_and_round_trips(tmp_path, name):
    data = yaml.safe_load(example_path("smoke").read_text())
    data["preset"] = name
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(data))
    sc, plain = Scene.load(path), resolve("smoke")
    changed = [i.split("=", 1) for i in PRESETS[name] if _get(plain, i.split("=", 1)[0]) != yaml.safe_load(i.split("=", 1)[1])]
    assert changed, f"preset {name} changes nothing in the smoke scene"
    for key, value in changed:
        assert _get(sc, key) == yaml.safe_load(value), key
    sc.save(tmp_path / "again.yaml")
    assert Scene.load(tmp_path / "again.yaml").to_dict() == {**sc.to_dict(), "preset": None}


def test_assignments_after_a_preset_win_and_before_it_lose():
    key, value = PRESETS["fast"][-1].split("=", 1)
    other = "0.0123" if key != "time.dt" else "0.000123"
    after = resolve("smoke").with_overrides(["preset=fast", f"{key}={other}"])
    before = resolve("smoke").with_overrides([f"{key}={other}", "preset=fast"])
    assert _get(after, key) == float(other) and _get(before, key) == yaml.safe_load(value)
    # a later override of a preset scene keeps the user's value (no re-application on the round trip)
    again = after.with_overrides(["fluid.tau=0.06"])
    assert _get(again, key) == float(other) and again.preset == "fast"


def test_a_saved_scene_keeps_keys_set_after_its_preset(tmp_path):
    """The workflow writes each run's resolved scene (preset, then per-run keys) to a file and the job loads it:
    the file must give the same scene. (It did not: loading re-applied `preset: fast`, and a halved time.dt of the
    quick config's strong-wind runs silently went back to t_c/20.)"""
    sc = resolve("smoke").with_overrides(["preset=fast", "time.dt=0.00125", "contact.t_c=0.05"])
    path = sc.save(tmp_path / "run.yaml")
    again = Scene.load(path)
    assert again.time.dt == 0.00125 and again.dt == sc.dt
    assert again.to_dict() == {**sc.to_dict(), "preset": None}
    assert "preset 'fast' applied" in path.read_text()


def test_unknown_preset_names_the_key_and_the_choices():
    with pytest.raises(ValueError, match=r"preset.*'nope'.*accurate.*fast"):
        resolve("smoke").with_overrides(["preset=nope"])
    with pytest.raises(ValueError, match="preset"):
        apply({}, "nope")
