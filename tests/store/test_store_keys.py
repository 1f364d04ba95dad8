"""Stage keys: stable, order-free, number-normalised hashes of exactly the given config subset."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from meva.store import canonical_json, select, stage_key

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
VAE_KEY = "vae-0123456789abcdef"


def test_key_equals_an_independently_computed_sha256_of_the_canonical_json():
    config = {"b": 2.0, "a": [1, "x", None, True, 0.5]}
    expected_text = (
        '{"config":{"a":[1,"x",null,true,0.5],"b":2},"schema":1,"stage":"video",'
        f'"upstream":{{"vae":"{VAE_KEY}"}}}}'
    )
    digest = hashlib.sha256(expected_text.encode()).hexdigest()
    assert stage_key("video", config, {"vae": VAE_KEY}) == f"video-{digest[:16]}"


def test_same_config_same_key_and_dictconfig_matches_plain_dict():
    plain = {"vae": {"lr": 1e-4, "layers": [512, 512]}, "seed": 3}
    assert stage_key("vae", plain, {}) == stage_key("vae", dict(plain), {})
    assert stage_key("vae", OmegaConf.create(plain), {}) == stage_key("vae", plain, {})


def test_key_ignores_dict_order_at_every_level():
    first = {"a": {"x": 1, "y": 2}, "b": [1, 2]}
    second = {"b": [1, 2], "a": {"y": 2, "x": 1}}
    assert stage_key("vae", first, {}) == stage_key("vae", second, {})
    up_first = {"vae": VAE_KEY, "motion": "motion-aaaaaaaaaaaaaaaa"}
    up_second = {"motion": "motion-aaaaaaaaaaaaaaaa", "vae": VAE_KEY}
    assert stage_key("eval", first, up_first) == stage_key("eval", first, up_second)


def test_integral_floats_hash_as_ints_but_bools_and_strings_stay_distinct():
    assert stage_key("vae", {"lr": 1}, {}) == stage_key("vae", {"lr": 1.0}, {})
    assert stage_key("vae", {"lr": -0.0}, {}) == stage_key("vae", {"lr": 0}, {})
    assert stage_key("vae", {"flag": True}, {}) != stage_key("vae", {"flag": 1}, {})
    assert stage_key("vae", {"n": "1"}, {}) != stage_key("vae", {"n": 1}, {})
    assert stage_key("vae", {"n": None}, {}) != stage_key("vae", {}, {})
    assert stage_key("vae", {"lr": 0.1}, {}) != stage_key("vae", {"lr": 0.1 + 1e-12}, {})
    assert canonical_json({"t": (1.0, 2.5)}) == '{"t":[1,2.5]}'


def test_changed_value_upstream_or_stage_changes_the_key():
    base = stage_key("video", {"model": {"use_ste": True}}, {"vae": VAE_KEY})
    assert stage_key("video", {"model": {"use_ste": False}}, {"vae": VAE_KEY}) != base
    assert stage_key("video", {"model": {"use_ste": True}}, {"vae": "vae-fedcba9876543210"}) != base
    assert stage_key("eval", {"model": {"use_ste": True}}, {"vae": VAE_KEY}) != base
    assert base.startswith("video-") and len(base) == len("video-") + 16


def test_interpolations_are_resolved_and_leftovers_rejected():
    cfg = OmegaConf.create({"base": 0.5, "vae": {"lr": "${base}", "name": "v${base}"}})
    assert stage_key("vae", cfg.vae, {}) == stage_key("vae", {"lr": 0.5, "name": "v0.5"}, {})
    with pytest.raises(ValueError, match=r"vae config\.lr: unresolved interpolation"):
        stage_key("vae", {"lr": "${base}"}, {})
    with pytest.raises(ValueError, match="cannot resolve"):
        stage_key("vae", OmegaConf.create({"lr": "???"}), {})


def test_unhashable_values_and_bad_names_raise_naming_the_problem():
    with pytest.raises(TypeError, match=r"vae config\.model\.net: object"):
        stage_key("vae", {"model": {"net": object()}}, {})
    with pytest.raises(ValueError, match="stage: expected a lower-case identifier"):
        stage_key("VAE/../x", {}, {})
    with pytest.raises(ValueError, match="key: expected a stage key"):
        stage_key("video", {}, {"vae": "../../etc"})


def test_select_picks_dotted_paths_resolves_only_them_and_names_missing_paths():
    cfg = OmegaConf.create(
        {
            "paths": {"root": "${hydra:runtime.cwd}"},  # unresolvable outside a Hydra app
            "seed": 7,
            "vae": {"lr": "${lr}", "log_every": 10, "net": {"width": 64}},
            "lr": 0.001,
        }
    )
    picked = select(cfg, ["vae", "seed"], exclude=["vae.log_every"])
    assert picked == {"vae": {"lr": 0.001, "net": {"width": 64}}, "seed": 7}
    assert select(cfg, ["vae.net.width"]) == {"vae": {"net": {"width": 64}}}
    with pytest.raises(ValueError, match=r"'vae\.lrr' does not exist"):
        select(cfg, ["vae.lrr"])
    with pytest.raises(ValueError, match=r"'vae\.log_evry' does not exist"):
        select(cfg, ["vae"], exclude=["vae.log_evry"])
    unresolvable = r"paths: cannot resolve.*(interpolation type hydra|HydraConfig was not set)"
    with pytest.raises(ValueError, match=unresolvable):
        select(cfg, ["paths"])
    with pytest.raises(TypeError, match="lists of dotted paths"):
        select(cfg, "vae")


def test_excluded_path_does_not_change_the_key():
    cfg = OmegaConf.create({"vae": {"lr": 0.1, "log_every": 10}})
    before = stage_key("vae", select(cfg, ["vae"], ["vae.log_every"]), {})
    cfg.vae.log_every = 500
    assert stage_key("vae", select(cfg, ["vae"], ["vae.log_every"]), {}) == before
    cfg.vae.lr = 0.2
    assert stage_key("vae", select(cfg, ["vae"], ["vae.log_every"]), {}) != before


def _keys_of(overrides: list[str]) -> dict[str, str]:
    """The three stage keys of the project's own composed config (subsets as in DESIGN.md)."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    vae = stage_key("vae", select(cfg, ["motion", "augment", "vae", "seed"]), {})
    video = stage_key("video", select(cfg, ["video", "model", "seed"]), {"vae": vae})
    evaluation = stage_key("eval", select(cfg, ["eval"]), {"video": video})
    return {"vae": vae, "video": video, "eval": evaluation}


def test_project_config_eval_only_change_keeps_video_key_augment_change_moves_both():
    base = _keys_of([])
    assert _keys_of([]) == base
    slerp = _keys_of(["eval.post_filter=slerp"])
    assert slerp["vae"] == base["vae"] and slerp["video"] == base["video"]
    assert slerp["eval"] != base["eval"]
    no_aug = _keys_of(["augment=none"])
    assert no_aug["vae"] != base["vae"] and no_aug["video"] != base["video"]
