"""Score distillation on tiny random models built offline from configs (tests/tiny_diffusion.py): the gradient
against the formula computed by hand, CFG, the t schedule, the augmentations, mixing, full `stylize --guidance
sds` and `generate` runs, reproducibility, clear errors for bad models, and no network access."""

import json
import shutil
import socket

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("diffusers")
pytest.importorskip("transformers")

import torch  # noqa: E402

from lowpoly.cli import main  # noqa: E402
from lowpoly.errors import InputError  # noqa: E402
from lowpoly.export import load  # noqa: E402
from lowpoly.models import load_diffusion, local_model  # noqa: E402
from lowpoly.optimize.factory import MixedGuidance  # noqa: E402
from lowpoly.optimize.sds import (  # noqa: E402
    SDSConfig,
    SDSGuidance,
    classifier_free,
    perspective_grid,
    sample_timestep,
    t_bounds,
)

from .tiny_diffusion import MAX_TOKENS, build_dpt, build_sd, build_sdxl  # noqa: E402


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("tiny-models")
    paths = build_sd(root)
    paths["sdxl"] = build_sdxl(root)["model"]
    paths["dpt"] = build_dpt(root)
    plain = root / "sd-plain"  # the same pipeline without a ControlNet
    shutil.copytree(paths["model"], plain)
    shutil.rmtree(plain / "controlnet")
    index = json.loads((plain / "model_index.json").read_text())
    index.pop("controlnet")
    index["_class_name"] = "StableDiffusionPipeline"
    (plain / "model_index.json").write_text(json.dumps(index))
    paths["plain"] = plain
    return paths


@pytest.fixture(scope="module")
def sd(tiny):
    return load_diffusion(tiny["model"])


@pytest.fixture(autouse=True)
def one_thread():
    """One torch thread, as `alps` runs: on a shared 2-core machine two threads spin against each other."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture
def no_network(monkeypatch):
    """The hub offline, and any socket connection attempt recorded and refused."""
    attempts = []

    def refuse(*args, **kwargs):
        attempts.append(args)
        raise OSError("network access attempted in a test")

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket.socket, "connect_ex", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    yield attempts
    assert attempts == []


def _mesh_render(seed=0):
    """A small mesh with a color field, rendered differentiably: (V leaf, field, render)."""
    from lowpoly.optimize.color_field import ColorField
    from lowpoly.optimize.modes import grid_mesh
    from lowpoly.optimize.raster import rasterize

    m = grid_mesh(24, 24, 32)
    rng = np.random.default_rng(seed)
    inner = (m.vertices > 0.5).all(1) & (m.vertices < 23.5).all(1)
    v = m.vertices + inner[:, None] * rng.uniform(-1.5, 1.5, m.vertices.shape)
    V = torch.tensor(v, dtype=torch.float32, requires_grad=True)
    field = ColorField(torch.tensor([[0.9, 0.2, 0.1], [0.1, 0.3, 0.8], [0.95, 0.9, 0.7]]), seed=seed)
    faces = torch.tensor(m.faces)
    bc = V[faces].mean(1) / 24.0
    img = rasterize(V * 2, faces, field.colors(bc), 48, 48)  # 48×48 render of a 24×24 domain
    return V, field, img


def _hand_text(models, prompt):
    """Text embeddings by hand: the pipeline's tokenizer and text encoder, padded to the model's length."""
    pipe = models.pipe
    ids = pipe.tokenizer(
        [prompt], padding="max_length", max_length=MAX_TOKENS, truncation=True, return_tensors="pt"
    ).input_ids
    with torch.no_grad():
        return pipe.text_encoder(ids)[0]


def test_sds_gradient_equals_the_formula(sd):
    """∂loss/∂θ = (∂z/∂θ)ᵀ · w(t)(ε̂ − ε), with ε̂ the CFG of a UNet + ControlNet call made here by hand."""
    models = sd
    cond, uncond = _hand_text(models, "a cat"), _hand_text(models, "")
    depth = np.linspace(0, 1, 20 * 30).reshape(20, 30)
    cfg = SDSConfig(augment=False, guidance_scale=7.5, controlnet_scale=0.7)
    g = SDSGuidance(models, "a cat", depth=depth, config=cfg, steps=10)
    t = 600
    noise = torch.randn(1, 4, 16, 16, generator=torch.Generator().manual_seed(3))

    V, field, img = _mesh_render()
    loss = g(img, t=t, noise=noise)
    loss.backward()
    got_v = V.grad.clone()
    got_w = field.W.grad.clone()

    # by hand
    V2, field2, img2 = _mesh_render()
    x = torch.nn.functional.interpolate(
        img2.permute(2, 0, 1)[None], size=(32, 32), mode="bilinear", antialias=True, align_corners=False
    )
    z = models.vae.encode(2 * x - 1).latent_dist.mean * models.vae.config.scaling_factor
    abar = models.pipe.scheduler.alphas_cumprod[t]
    zt = abar.sqrt() * z.detach() + (1 - abar).sqrt() * noise
    d = torch.nn.functional.interpolate(
        torch.tensor(depth, dtype=torch.float32)[None, None], size=(32, 32), mode="bilinear", antialias=True
    ).expand(1, 3, 32, 32)
    eps = []
    with torch.no_grad():
        for emb in (uncond, cond):
            down, mid = models.controlnet(
                zt, t, encoder_hidden_states=emb, controlnet_cond=d, conditioning_scale=0.7, return_dict=False
            )
            eps.append(
                models.unet(
                    zt,
                    t,
                    encoder_hidden_states=emb,
                    down_block_additional_residuals=down,
                    mid_block_additional_residual=mid,
                ).sample
            )
    eps_hat = eps[0] + 7.5 * (eps[1] - eps[0])
    grad = (1 - abar) * (eps_hat - noise)
    want_v, want_w = torch.autograd.grad(z, [V2, field2.W], grad_outputs=grad)

    assert float(got_v.abs().max()) > 0 and float(got_w.abs().max()) > 0
    # float32 batching (CFG's two predictions in one call vs two) differs by ~1e-5 of the largest entry
    assert torch.allclose(g.last["grad"], grad, rtol=1e-4, atol=1e-5 * float(grad.abs().max()))
    assert torch.allclose(got_v, want_v, rtol=1e-3, atol=1e-4 * float(want_v.abs().max()))
    assert torch.allclose(got_w, want_w, rtol=1e-3, atol=1e-4 * float(want_w.abs().max()))
    assert float(loss.detach()) == pytest.approx(0.5 * float((grad**2).sum()), rel=1e-4)


def test_cfg_combines_the_two_predictions(sd):
    """ε̂ = ε_u + s·(ε_c − ε_u): the gradients at s = 0 and s = 1 are w(ε_u − ε) and w(ε_c − ε); any s is
    their affine combination."""
    models = sd
    _, _, img = _mesh_render()
    img = img.detach()
    noise = torch.randn(1, 4, 16, 16, generator=torch.Generator().manual_seed(1))
    grads = {}
    for s in (0.0, 1.0, 40.0):
        g = SDSGuidance(models, "a dog", config=SDSConfig(augment=False, guidance_scale=s))
        g(img, t=300, noise=noise)
        grads[s] = g.last["grad"]
        u, c = g.predictions(
            models.alphas_cumprod[300].sqrt() * g.last["latents"]
            + (1 - models.alphas_cumprod[300]).sqrt() * noise,
            300,
            g.control(32, 32),
        )
        assert torch.allclose(grads[s], (1 - models.alphas_cumprod[300]) * (classifier_free(u, c, s) - noise))
    assert not torch.allclose(grads[0.0], grads[1.0])  # the prompt matters
    assert torch.allclose(grads[40.0], grads[0.0] + 40.0 * (grads[1.0] - grads[0.0]), rtol=1e-4, atol=1e-4)


def test_v_prediction_is_converted_to_noise(sd):
    """SD 2.x's v-prediction models: ε = √ᾱ_t·v + √(1 − ᾱ_t)·z_t (the same network read as predicting v)."""
    import dataclasses

    vmodels = dataclasses.replace(sd, prediction_type="v_prediction")
    ge, gv = (SDSGuidance(m, "a cat", config=SDSConfig(augment=False)) for m in (sd, vmodels))
    zt = torch.randn(1, 4, 16, 16, generator=torch.Generator().manual_seed(0))
    a = sd.alphas_cumprod[450]
    eps = ge.predictions(zt, 450, ge.control(32, 32))
    for e, v in zip(eps, gv.predictions(zt, 450, gv.control(32, 32)), strict=True):
        assert torch.allclose(v, a.sqrt() * e + (1 - a).sqrt() * zt, atol=1e-5)


def test_t_schedule():
    cfg = SDSConfig()
    assert t_bounds(0, 200, cfg) == (0.02, 0.98)
    assert t_bounds(50, 200, cfg) == (0.02, pytest.approx(0.89))  # halfway through the anneal
    assert t_bounds(100, 200, cfg) == t_bounds(199, 200, cfg) == (0.02, 0.8)
    assert t_bounds(5, 0, cfg) == (0.02, 0.8)
    gen = torch.Generator().manual_seed(0)
    early = [sample_timestep(0, 200, 1000, cfg, gen) for _ in range(3000)]
    late = [sample_timestep(150, 200, 1000, cfg, gen) for _ in range(3000)]
    assert min(early) == 20 and max(early) == 980  # uniform over the inclusive integer range
    assert min(late) == 20 and max(late) == 800
    assert abs(np.mean(early) - 500) < 15 and abs(np.mean(late) - 410) < 15
    g1, g2 = torch.Generator().manual_seed(5), torch.Generator().manual_seed(5)
    assert [sample_timestep(3, 9, 1000, cfg, g1) for _ in range(5)] == [
        sample_timestep(3, 9, 1000, cfg, g2) for _ in range(5)
    ]


def test_weighting_is_one_minus_alpha_bar(sd):
    models = sd
    _, _, img = _mesh_render()
    noise = torch.randn(1, 4, 16, 16, generator=torch.Generator().manual_seed(2))
    out = {}
    for w in ("one-minus-alpha", "constant"):
        g = SDSGuidance(models, "a cat", config=SDSConfig(augment=False, weighting=w))
        g(img.detach(), t=100, noise=noise)
        out[w] = g.last["grad"]
    assert torch.allclose(out["one-minus-alpha"], (1 - models.alphas_cumprod[100]) * out["constant"])


def test_perspective_grid_maps_corners_and_identity():
    img = torch.rand(1, 3, 12, 16)
    ident = perspective_grid(12, 16, 0.0, torch.Generator().manual_seed(0))
    same = torch.nn.functional.grid_sample(img, ident, align_corners=False)
    assert torch.allclose(same, img, atol=1e-5)
    grid = perspective_grid(12, 16, 0.3, torch.Generator().manual_seed(0))
    assert grid.shape == (1, 12, 16, 2)
    # every output pixel looks inside a slightly larger box (corners move inward, so the edges look outward)
    assert float(grid.abs().max()) < 1.6 and not torch.allclose(grid, ident)


def test_augmentations_move_the_depth_with_the_render(sd):
    models = sd
    cfg = SDSConfig(hflip_p=1.0, perspective_p=0.0, grayscale_p=0.0)
    depth = np.tile(np.linspace(0, 1, 32), (32, 1))  # left dark, right light
    g = SDSGuidance(models, "a cat", depth=depth, config=cfg)
    x = torch.zeros(1, 3, 32, 32)
    x[..., 16:] = 1.0  # the render: right half white
    xa, ca = g.augment(x, g.control(32, 32))
    assert float(xa[..., :16].mean()) == 1.0 and float(ca[0, 0, :, 0].mean()) > 0.9  # both flipped
    gray = SDSGuidance(models, "a cat", config=SDSConfig(hflip_p=0, perspective_p=0, grayscale_p=1.0))
    rgb = torch.rand(1, 3, 8, 8)
    out, _ = gray.augment(rgb, torch.zeros(1, 3, 8, 8))
    assert torch.allclose(out[:, 0], out[:, 1]) and torch.allclose(out[:, 1], out[:, 2])


def test_mixed_guidance_combines_gradients_as_documented():
    target = torch.rand(6, 6, 3)

    def image_loss(x):
        return ((x - target) ** 2).sum()

    def fake_sds(x):
        return (x * torch.linspace(-1, 1, 108).reshape(6, 6, 3)).sum() * 100.0

    mix = MixedGuidance(image_loss, fake_sds, image_weight=1.0, sds_weight=0.5)
    x = torch.rand(6, 6, 3, requires_grad=True)
    mix(x).backward()
    gi = 2 * (x.detach() - target)
    gs = torch.linspace(-1, 1, 108).reshape(6, 6, 3)
    want = gi + 0.5 * gi.norm() * gs / gs.norm()
    assert torch.allclose(x.grad, want, atol=1e-6)


def test_sdxl_pipeline_runs_one_step(tiny):
    models = load_diffusion(tiny["sdxl"])
    assert models.xl and models.controlnet is not None
    V, field, img = _mesh_render()
    g = SDSGuidance(models, "a cat", depth=np.ones((8, 8)), config=SDSConfig(augment=False))
    g(img).backward()
    assert torch.isfinite(V.grad).all() and float(V.grad.abs().max()) > 0


def _run(args, capsys):
    rc = main(args)
    return rc, capsys.readouterr().err


def test_stylize_sds_full_run_is_valid_with_exact_faces(tiny, tmp_path, capsys, no_network):
    out = tmp_path / "fox.svg"
    args = ["stylize", "example:astronaut", "-o", str(out), "--method", "alps", "--faces", "40"]
    args += ["--size", "64", "--steps", "8", "--refine-steps", "3", "--palette", "slowly"]
    args += ["--guidance", "sds", "--prompt", "a cat", "--model", str(tiny["model"])]
    args += ["--depth-model", str(tiny["dpt"])]
    rc, err = _run(args, capsys)
    assert rc == 0, err
    m = load(out)
    assert m.n_faces == 40 and m.is_valid()
    assert set(map(tuple, np.round(m.colors, 3))) <= set(map(tuple, np.round(m.palette.colors, 3)))


def test_stylize_image_plus_sds_with_a_depth_map_and_controlnet(tiny, tmp_path, capsys, no_network):
    from PIL import Image

    dmap = tmp_path / "depth.png"
    Image.fromarray((np.tile(np.linspace(0, 255, 64), (64, 1))).astype(np.uint8)).save(dmap)
    out = tmp_path / "mix.json"
    args = ["stylize", "example:astronaut", "-o", str(out), "--method", "alps", "--faces", "24"]
    args += ["--size", "48", "--steps", "4", "--refine-steps", "2", "--palette", "slowly"]
    args += ["--guidance", "image+sds"]
    args += ["--prompt", "a dog", "--model", str(tiny["plain"]), "--controlnet", str(tiny["controlnet"])]
    args += ["--depth", str(dmap), "--sds-weight", "0.5", "--cfg", "10"]
    rc, err = _run(args, capsys)
    assert rc == 0, err
    m = load(out)
    assert m.n_faces == 24 and m.is_valid()
    assert m.meta["options"]["guidance_kind"] == "image+sds"


def test_generate_full_run_is_valid_with_exact_faces(tiny, tmp_path, capsys, no_network):
    out = tmp_path / "cone.json"
    args = ["generate", "a cat", "-o", str(out), "--model", str(tiny["model"]), "--palette", "borkfest"]
    args += ["--faces", "30", "--size", "64", "--steps", "6", "--refine-steps", "2", "--seed", "4"]
    rc, err = _run(args, capsys)
    assert rc == 0, err
    m = load(out)
    assert m.n_faces == 30 and m.is_valid() and (m.width, m.height) == (64, 64)
    assert m.meta["method"] == "generate" and m.meta["options"]["prompt"] == "a cat"


def test_same_seed_same_result_on_cpu(tiny):
    from lowpoly.generate import generate

    def once(seed):
        return generate(
            "a cat", 20, model=tiny["model"], palette="slowly", size=40, seed=seed, steps=4, refine_steps=2
        )

    a, b, c = once(1), once(1), once(2)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert np.array_equal(a.colors, b.colors)
    assert not (a.vertices.shape == c.vertices.shape and np.allclose(a.vertices, c.vertices))


@pytest.mark.parametrize(
    "model, expect",
    [
        ("missing", "is neither a file, a folder nor a hub id in the local cache"),
        ("dpt", "is not a diffusers pipeline folder (no model_index.json)"),
        ("file", "is a .txt file"),
        ("nobody/uncached-model", "is neither a file, a folder nor a hub id in the local cache"),
        ("ckpt", "could not be loaded offline"),
    ],
)
def test_bad_model_is_one_clear_line_and_exit_2(tiny, tmp_path, capsys, no_network, model, expect):
    from safetensors.torch import save_file

    (tmp_path / "notes.txt").write_text("not a model")
    save_file({"model.diffusion_model.x": torch.zeros(2)}, str(tmp_path / "bogus.safetensors"))
    spec = {"missing": str(tmp_path / "nope"), "dpt": str(tiny["dpt"]), "file": str(tmp_path / "notes.txt")}
    spec["ckpt"] = str(tmp_path / "bogus.safetensors")
    out = tmp_path / "x.svg"
    for cmd in (
        ["generate", "a cat", "-o", str(out), "--model", spec.get(model, model)],
        ["stylize", "example:astronaut", "-o", str(out), "--method", "alps", "--guidance", "sds"]
        + ["--prompt", "a cat", "--model", spec.get(model, model)],
    ):
        rc, err = _run(cmd, capsys)
        assert rc == 2
        assert err.count("\n") == 1 and "Traceback" not in err and expect in err, err
        assert not out.exists()


def test_other_bad_requests_are_clear(tiny, tmp_path, capsys):
    out = tmp_path / "x.svg"
    base = ["stylize", "example:astronaut", "-o", str(out), "--method", "alps"]
    sds = ["--guidance", "sds", "--prompt", "x", "--model"]
    sd, plain, cn, dpt = (str(tiny[k]) for k in ("model", "plain", "controlnet", "dpt"))
    cases = [
        (["--prompt", "a cat"], "for --guidance sds or image+sds"),
        (["--guidance", "sds", "--model", sd], "needs a text prompt"),
        (["--guidance", "sds", "--prompt", "a cat"], "needs a diffusion model"),
        (sds + [plain, "--depth-model", dpt], "a depth map needs a depth ControlNet"),
        (sds + [sd, "--controlnet", dpt], "describes a DPTForDepthEstimation model"),
        (sds + [sd, "--depth-model", cn], "could not be loaded as a depth-estimation model"),
        (sds + [sd, "--depth-model", dpt, "--depth", dpt], "not both"),
        (sds + [sd, "--sds-weight", "-1"], "--sds-weight must be a number >= 0"),
    ]
    if not torch.cuda.is_available():
        cases.append((sds + [sd, "--device", "cuda"], "no CUDA GPU"))
    for extra, expect in cases:
        rc, err = _run(base + extra, capsys)
        assert rc == 2 and err.count("\n") == 1 and expect in err, err
        assert not out.exists()
    rc, err = _run(["generate", "a cat", "-o", str(out), "--model", sd, "--palette", "auto:8"], capsys)
    assert rc == 2 and "fixed palette" in err


def _fake_cache(cache, repo_id, folder):
    """Lay `folder` out as the hub cache does: models--owner--name/{refs/main, snapshots/<commit>/...}."""
    root = cache / ("models--" + repo_id.replace("/", "--"))
    commit = "0" * 40
    (root / "refs").mkdir(parents=True)
    (root / "refs" / "main").write_text(commit)
    shutil.copytree(folder, root / "snapshots" / commit)
    return root / "snapshots" / commit


def test_hub_ids_resolve_from_the_local_cache_only(tiny, tmp_path, monkeypatch, no_network):
    import huggingface_hub.constants as hc

    cache = tmp_path / "hub"
    snap = _fake_cache(cache, "someone/tiny-sd", tiny["model"])
    monkeypatch.setattr(hc, "HF_HUB_CACHE", str(cache))
    assert local_model("someone/tiny-sd", "diffusion model") == snap
    models = load_diffusion("someone/tiny-sd")
    assert models.controlnet is not None
    with pytest.raises(InputError, match="never downloaded"):
        local_model("someone/not-cached", "diffusion model")


def test_semantic_scores_accept_a_cached_hub_id(tmp_path, monkeypatch, no_network):
    import huggingface_hub.constants as hc
    from transformers import CLIPConfig, CLIPModel

    from lowpoly.semantic import Scorer

    from .tiny_diffusion import tokenizer

    clip = tmp_path / "clip"
    CLIPModel(
        CLIPConfig(
            text_config=dict(
                vocab_size=13,
                hidden_size=16,
                intermediate_size=32,
                num_hidden_layers=1,
                num_attention_heads=2,
            ),
            vision_config=dict(
                hidden_size=16,
                intermediate_size=32,
                num_hidden_layers=1,
                num_attention_heads=2,
                image_size=32,
                patch_size=8,
            ),
            projection_dim=8,
        )
    ).save_pretrained(str(clip))
    tokenizer(clip)
    cache = tmp_path / "hub"
    _fake_cache(cache, "someone/tiny-clip", clip)
    monkeypatch.setattr(hc, "HF_HUB_CACHE", str(cache))
    scorer, skipped = Scorer.from_paths("someone/tiny-clip", None, env={})
    img = np.random.default_rng(0).random((40, 40, 3))
    s = scorer.scores(img, img, prompt="a cat")
    assert s["clip"] == pytest.approx(1.0, abs=1e-5) and -1 <= s["clip_text"] <= 1


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 500), st.integers(0, 500), st.integers(2, 2000))
def test_sampled_t_stays_in_the_schedule(step, steps, n_train):
    cfg = SDSConfig()
    lo, hi = t_bounds(step, steps, cfg)
    assert cfg.t_min == lo and cfg.t_max_end <= hi <= cfg.t_max
    t = sample_timestep(step, steps, n_train, cfg, torch.Generator().manual_seed(step))
    assert 0 <= t < n_train
    assert round(lo * n_train) <= t <= max(round(lo * n_train), round(hi * n_train))


@settings(max_examples=80, deadline=None)
@given(
    st.one_of(
        st.integers(-50, 9000).map(str),
        st.tuples(st.integers(0, 9000), st.integers(0, 9000)).map(lambda wh: f"{wh[0]}x{wh[1]}"),
        st.text(max_size=8),
    )
)
def test_generate_size_is_parsed_or_refused(text):
    from lowpoly.generate import parse_size

    try:
        w, h = parse_size(text)
    except InputError as e:
        assert "`size`" in str(e)  # the parameter; the CLI shows it as --size
        return
    assert 16 <= w <= 8192 and 16 <= h <= 8192
    assert parse_size(f"{w}x{h}") == (w, h)
