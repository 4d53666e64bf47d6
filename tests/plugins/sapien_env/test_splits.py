"""Split seeds and episode files."""

from __future__ import annotations

from step_plugins.sapien_env import splits
from step_plugins.sapien_env.params import SapienEnvParams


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
