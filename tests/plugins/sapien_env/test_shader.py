"""Our shader pack: SAPIEN's "minimal" pack without image-based lighting, with the same pictures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from step_framework.types import Action
from step_plugins.sapien_env import scene, shader
from step_plugins.sapien_env.environment import SapienEnvironment


def test_derived_pack_drops_only_image_based_lighting(monkeypatch, tmp_path):
    monkeypatch.setenv("STEP_CACHE_DIR", str(tmp_path))
    shader.shader_dir.cache_clear()
    try:
        folder = Path(shader.shader_dir())
    finally:
        shader.shader_dir.cache_clear()
    assert folder.parent.parent == tmp_path / "sapien_shader" and folder.name == "minimal"
    stock = {p.name: p.read_text() for p in shader.STOCK.iterdir() if p.is_file()}
    derived = {p.name: p.read_text() for p in folder.iterdir()}
    assert derived.keys() == stock.keys()
    changed = {name for name in stock if derived[name] != stock[name]}
    assert changed == {name for name, text in stock.items() if "samplerBRDFLUT" in text} and changed
    assert not any("samplerBRDFLUT" in text for text in derived.values())
    assert sum("textureLod(samplerEnvironment" in text for text in stock.values()) == 2  # gbuffer and composite
    assert not any("textureLod(samplerEnvironment" in text for text in derived.values())
    assert (folder.parent / "common" / "lights.glsl").is_file()  # what the pack's files include


def test_unexpected_sapien_files_fall_back_to_the_stock_pack(monkeypatch, tmp_path, caplog):
    source = "layout(set = 3, binding = 8) uniform sampler2D samplerBRDFLUT;\nvec2 a = texture(samplerBRDFLUT, uv).xy;\n"
    assert "samplerBRDFLUT" not in shader._derive(source)
    assert shader._derive(source + "vec2 b = texture(samplerBRDFLUT, uv).xy;\n") is None  # a second use
    assert shader._derive("uniform sampler2D samplerBRDFLUT;\n") is None  # declared another way
    cube = "layout(set = 2, binding = 7) uniform samplerCube samplerEnvironment;\n"
    assert shader._derive(cube + "vec3 c = textureLod(samplerEnvironment, n, 5).rgb;\n") == cube + "vec3 c = vec4(0.0).rgb;\n"
    assert shader._derive(cube + "vec4 c = texture(samplerEnvironment, n);\n") is None  # sampled another way
    monkeypatch.setenv("STEP_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(shader, "_sources", lambda: {"gbuffer.frag": "uniform sampler2D samplerBRDFLUT;\n"})
    shader.shader_dir.cache_clear()
    try:
        assert shader.shader_dir() == str(shader.STOCK)
    finally:
        shader.shader_dir.cache_clear()
    assert "using it as it is" in caplog.text and not (tmp_path / "sapien_shader").exists()


def _frames(environment: SapienEnvironment, episode) -> list[np.ndarray]:
    obs = environment.reset(episode)
    frames = []
    for name in ["RotateLeft", "MoveAhead", "LookDown", "RotateRight", "MoveAhead"]:
        frames += [obs.rgb, obs.depth, obs.instance_ids]
        obs = environment.step(Action(name))
    return frames


def test_both_packs_render_byte_identical_frames(env, episodes, small_params, monkeypatch):
    ours = [_frames(env, e) for e in episodes[:3]]
    asked: list[str] = []
    monkeypatch.setattr(scene, "shader_dir", lambda: asked.append("stock") or str(shader.STOCK))
    stock_env = SapienEnvironment(small_params)
    stock_env._episodes = episodes
    try:
        stock = [_frames(stock_env, e) for e in episodes[:3]]
    finally:
        stock_env.close()
    assert asked  # the stock environment's cameras were made with SAPIEN's own pack
    for a, b in zip(ours, stock, strict=True):
        assert all(x.tobytes() == y.tobytes() for x, y in zip(a, b, strict=True))
