"""Semantic scores from local model files only: a tiny random CLIP built from a config stands in for a real
one (nothing is downloaded)."""

import json

import numpy as np
import pytest

from lowpoly.errors import InputError
from lowpoly.semantic import AESTHETIC_ENV, CLIP_ENV, Scorer, aesthetic_mlp

from .tiny_diffusion import MERGES, VOCAB


def test_skipped_with_clear_messages_without_paths():
    scorer, skipped = Scorer.from_paths(None, None, env={})
    assert scorer is None
    assert skipped[0].startswith("CLIPScore skipped") and "never downloaded" in skipped[0]
    assert skipped[1].startswith("aesthetic score skipped")


def test_missing_folder_is_an_input_error(tmp_path):
    pytest.importorskip("transformers")
    with pytest.raises(InputError, match="CLIP model .* never downloaded"):
        Scorer.from_paths(str(tmp_path / "nope"), None, env={})
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="config.json"):
        Scorer.from_paths(str(tmp_path / "empty"), None, env={})


@pytest.fixture(scope="module")
def tiny_clip(tmp_path_factory):
    pytest.importorskip("transformers")
    import torch
    from transformers import CLIPConfig, CLIPModel

    d = tmp_path_factory.mktemp("clip")
    torch.manual_seed(0)
    cfg = CLIPConfig(
        text_config=dict(
            vocab_size=16,
            hidden_size=16,
            intermediate_size=32,
            num_hidden_layers=1,
            num_attention_heads=2,
            max_position_embeddings=16,
            bos_token_id=0,
            eos_token_id=1,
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
    CLIPModel(cfg).save_pretrained(str(d))
    (d / "vocab.json").write_text(json.dumps(VOCAB))
    (d / "merges.txt").write_text(MERGES)
    aes = d.parent / "aesthetic.pth"
    torch.save(aesthetic_mlp(8).state_dict(), aes)
    return d, aes


def test_scores_from_a_tiny_local_clip(tiny_clip):
    import torch

    folder, aes = tiny_clip
    scorer, skipped = Scorer.from_paths(str(folder), str(aes), env={})
    assert skipped == []
    rng = np.random.default_rng(0)
    a, b = rng.random((40, 50, 3)), rng.random((40, 50, 3))
    s = scorer.scores(a, a, prompt="a cat")
    assert s["clip"] == pytest.approx(1.0, abs=1e-5)  # an image is most similar to itself
    assert -1 <= scorer.scores(a, b)["clip"] <= 1
    assert -1 <= s["clip_text"] <= 1
    # the tokenizer read the folder's vocabulary (transformers 5 ignores vocab_file= in the constructor)
    assert scorer._tokenizer("a cat dog")["input_ids"] == [0, 2, 7, 12, 1]
    mlp = aesthetic_mlp(8)
    mlp.load_state_dict(torch.load(aes, weights_only=True))
    with torch.no_grad():
        want = float(mlp.eval()(torch.from_numpy(scorer.embed(a)[None]))[0, 0])
    assert s["aesthetic"] == pytest.approx(want, rel=1e-5)


def test_paths_from_environment_and_size_check(tiny_clip, tmp_path):
    import torch

    folder, aes = tiny_clip
    scorer, skipped = Scorer.from_paths(None, None, env={CLIP_ENV: str(folder)})
    assert scorer is not None and skipped[0].startswith("aesthetic score skipped")
    wrong = tmp_path / "wrong.pth"
    torch.save(aesthetic_mlp(768).state_dict(), wrong)
    with pytest.raises(InputError, match="768-d"):
        Scorer.from_paths(None, None, env={CLIP_ENV: str(folder), AESTHETIC_ENV: str(wrong)})
