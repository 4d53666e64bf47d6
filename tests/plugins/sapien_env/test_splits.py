"""Split seeds and episode files."""

from __future__ import annotations

import shutil
from collections import Counter
from pathlib import Path

import pytest

import step_framework
from step_plugins.sapien_env import params, splits
from step_plugins.sapien_env.instructions import goal_sentences, step_sentences
from step_plugins.sapien_env.params import SapienEnvParams
from step_plugins.sapien_env.tasks import TASK_TYPES


def _config(**kw) -> splits.SplitConfig:
    params = SapienEnvParams(**{"split": "custom", "episodes": 2, "seed_start": 321, "task_types": ("objectnav",), **kw})
    return splits.SplitConfig.from_params(params)


def test_episode_files_are_written_once_and_reloaded(tmp_path):
    config = _config()
    first = splits.load_or_build(config, tmp_path)
    files = list(tmp_path.glob("custom-*.jsonl"))
    assert len(files) == 1 and len(files[0].read_text().splitlines()) == len(first) == 2
    again = splits.load_or_build(config, tmp_path)
    assert [e.to_dict() for e in again] == [e.to_dict() for e in first]
    other = _config(seed_start=322)
    assert other.key() != config.key()


def test_split_seed_ranges_keep_unseen_layouts_out_of_train():
    train = _config(split="train", episodes=200)
    seen = _config(split="valid_seen", episodes=40)
    unseen = _config(split="valid_unseen", episodes=40)
    train_layouts = {splits.seeds_for(train, k, s)[0] for k in range(200) for s in range(4)}
    assert {splits.seeds_for(seen, k, s)[0] for k in range(40) for s in range(4)} <= train_layouts
    assert not {splits.seeds_for(unseen, k, s)[0] for k in range(40) for s in range(4)} & train_layouts
    assert {splits.seeds_for(seen, k)[1] for k in range(40)}.isdisjoint({splits.seeds_for(train, k)[1] for k in range(200)})


def test_expert_record_has_poses_for_the_data_engine():
    episode = splits.build_split(_config(episodes=1))[0]
    actions = episode.info["expert_actions"]
    assert len(actions) == episode.expert_length
    assert all(len(a["pose"]) == 4 and a["success"] for a in actions)


def test_the_split_config_comes_from_the_params_with_per_split_default_sizes():
    config = splits.SplitConfig.from_params(SapienEnvParams(split="valid_seen", width=160, height=120))
    assert (config.split, config.episodes, config.sim) == ("valid_seen", 40, SapienEnvParams(width=160, height=120).sim_config())
    assert _config().episodes == 2 and _config().task_types == ("objectnav",)


NAMED = ("train", "valid_seen", "valid_unseen", "test_seen", "test_unseen")


def _layouts(split: str, ks) -> set[int]:
    config = _config(split=split, episodes=1)
    return {splits.seeds_for(config, k, shift)[0] for k in ks for shift in range(splits.MAX_ATTEMPTS + 1)}


def test_unseen_layouts_are_never_train_or_valid_layouts_for_any_shift():
    ks = range(1000)  # five times the largest default split, every shift up to MAX_ATTEMPTS
    train, valid_seen, test_seen = (_layouts(s, ks) for s in ("train", "valid_seen", "test_seen"))
    valid_unseen, test_unseen = _layouts("valid_unseen", ks), _layouts("test_unseen", ks)
    assert valid_seen <= train and test_seen <= train
    assert not valid_unseen & train and not test_unseen & train and not test_unseen & valid_unseen
    # the largest split there may be: its highest valid_unseen seed stays below the lowest test_unseen seed
    top = max(_layouts("valid_unseen", [splits.MAX_EPISODES - 1]))
    assert top < min(_layouts("test_unseen", [0])) and min(_layouts("valid_unseen", [0])) > max(train)
    with pytest.raises(ValueError, match="at most"):
        splits.seeds_for(_config(split="test_unseen"), splits.MAX_EPISODES)


def test_no_object_seed_repeats_across_splits_or_attempts():
    owners: dict[int, str] = {}
    for split in NAMED:
        config = _config(split=split, episodes=1)
        for k in range(params.DEFAULT_SIZES[split] * 2):
            for attempt in range(splits.MAX_ATTEMPTS):
                seed = splits.attempt_seeds(config, k, attempt)[1]
                assert owners.setdefault(seed, split) == split, (split, k, attempt)


def test_the_split_files_key_covers_every_module_generation_runs(tmp_path):
    shutil.copytree(Path(splits.__file__).parent, tmp_path / "plugins" / "sapien_env")
    shutil.copy(Path(splits.__file__).parent.parent / "__init__.py", tmp_path / "plugins" / "__init__.py")
    shutil.copytree(Path(step_framework.__file__).parent, tmp_path / "step_framework")
    roots = (("step_plugins", tmp_path / "plugins"), ("step_framework", tmp_path / "step_framework"))
    files = splits.code_files(roots)
    names = {path.relative_to(tmp_path).as_posix() for path in files.values()}
    assert {f"plugins/sapien_env/{p.name}" for p in (tmp_path / "plugins" / "sapien_env").glob("*.py")} <= names
    assert {"step_framework/types.py", "step_framework/vocabulary.py", "step_framework/__init__.py"} <= names
    code_hash = splits._code_hash.__wrapped__
    before = code_hash(roots)
    assert before == splits._code_hash()  # the copy hashes like the real package
    for path in files.values():
        text = path.read_text()
        path.write_text(text + "\n# changed\n")
        assert code_hash(roots) != before, path
        path.write_text(text)
    assert code_hash(roots) == before


@pytest.fixture(scope="module")
def unverified():
    """The default train, test_seen and test_unseen splits without expert verification (seconds,
    and the same layouts, tasks and instructions where the expert fails no first candidate)."""
    return {split: splits.build_split(splits.SplitConfig.from_params(SapienEnvParams(split=split, episodes_dir=None)),
                                      verify=False)
            for split in ("train", "test_seen", "test_unseen")}


def _uses_reserved(episode) -> bool:
    slots = episode.info["task"]["slots"]
    seen_goals = set(goal_sentences(episode.task_type, slots, allow_reserved=False))
    if (episode.instruction, episode.info["template"]) not in seen_goals:
        return True
    return any(sub.text not in step_sentences(sub.action, sub.target, sub.receptacle, allow_reserved=False)
               for sub in episode.subgoals)


def test_train_never_uses_a_reserved_phrasing_and_test_unseen_does(unverified):
    assert len(unverified["train"]) == params.DEFAULT_SIZES["train"]
    assert not [e.episode_id for e in unverified["train"] + unverified["test_seen"] if _uses_reserved(e)]
    assert sum(_uses_reserved(e) for e in unverified["test_unseen"]) > len(unverified["test_unseen"]) // 2


def test_no_reserved_phrase_occurs_in_a_seen_split_even_as_words(unverified):
    from step_plugins.planning.language import normalize
    from step_plugins.sapien_env.phrases import RESERVED_PHRASES

    for episode in unverified["train"] + unverified["test_seen"]:
        for text in (episode.instruction, *episode.step_instructions):
            words = normalize(text)
            assert not [p for p in RESERVED_PHRASES if f" {p} " in words], (episode.episode_id, text)


def test_test_splits_hold_25_episodes_of_each_task_type(unverified):
    for split in ("test_seen", "test_unseen"):
        episodes = unverified[split]
        assert [e.episode_id for e in episodes] == [f"{split}-{k:04d}" for k in range(200)]
        assert Counter(e.task_type for e in episodes) == {t: 25 for t in TASK_TYPES}
        # the type is episode k's, whatever its attempts did
        assert all(e.task_type == TASK_TYPES[k % len(TASK_TYPES)] for k, e in enumerate(episodes))


def test_an_unsolvable_episode_is_stood_in_for_by_one_of_the_same_type(monkeypatch):
    config = splits.SplitConfig.from_params(SapienEnvParams(split="test_seen", episodes=16, verify=False))
    real = splits.make_episode
    asked = []

    def flaky(config, k, verify=True, index=None):
        asked.append(k)
        return None if k == 3 else real(config, k, verify, index)

    monkeypatch.setattr(splits, "make_episode", flaky)
    episodes = splits.build_split(config, verify=False)
    stride = splits.lap_stride(config)
    assert stride == 16 and 3 + stride in asked
    assert [e.episode_id for e in episodes] == [f"test_seen-{k:04d}" for k in range(16)]
    assert episodes[3].task_type == config.task_types[3 % len(config.task_types)]
    assert Counter(e.task_type for e in episodes) == Counter({t: 2 for t in TASK_TYPES})
