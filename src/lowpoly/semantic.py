"""Semantic scores of a result (ALPS, Sec. 4.1.2, Table 2): CLIP similarity to the input (CLIPScore) and the
LAION aesthetic predictor — only from model files the user already has; nothing is ever downloaded.

- CLIPScore: the cosine of the CLIP image embeddings of the render and of the input image; with a text
  prompt, also the cosine between the render's embedding and the prompt's (Hessel et al. 2021 without the
  2.5 scale). Give a local Hugging Face CLIP folder (config.json, weights; vocab.json + merges.txt for
  prompts), or a hub id already in the local cache (`lowpoly.models.local_model`), via ``clip=PATH`` or
  ``LOWPOLY_CLIP_MODEL``.
- Aesthetic: the LAION "improved aesthetic predictor" (Schuhmann 2023), an MLP 768→1024→128→64→16→1 on the
  L2-normalised CLIP ViT-L/14 image embedding; give its state-dict file (e.g.
  ``sac+logos+ava1-l14-linearMSE.pth``) via ``aesthetic=PATH`` or ``LOWPOLY_AESTHETIC_MODEL``. It needs the
  CLIP model it was trained on (ViT-L/14) for meaningful numbers; the code checks only the sizes.

`Scorer.from_paths` returns the scorer and, for each score it cannot compute, a one-line reason.

Examples
--------
>>> scorer, skipped = Scorer.from_paths(clip=None, aesthetic=None, env={})
>>> scorer is None, skipped[0].startswith("CLIPScore skipped")
(True, True)
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .errors import InputError

CLIP_ENV = "LOWPOLY_CLIP_MODEL"
AESTHETIC_ENV = "LOWPOLY_AESTHETIC_MODEL"
_MEAN = np.array([0.48145466, 0.4578275, 0.40821073])
_STD = np.array([0.26862954, 0.26130258, 0.27577711])


def aesthetic_mlp(input_size: int = 768):
    """The LAION aesthetic predictor's network; its state-dict keys are ``layers.{0,2,4,6,7}.*``."""
    import torch.nn as nn

    class AestheticMLP(nn.Module):
        def __init__(self):
            super().__init__()
            self.layers = nn.Sequential(
                nn.Linear(input_size, 1024),
                nn.Dropout(0.2),
                nn.Linear(1024, 128),
                nn.Dropout(0.2),
                nn.Linear(128, 64),
                nn.Dropout(0.1),
                nn.Linear(64, 16),
                nn.Linear(16, 1),
            )

        def forward(self, x):
            return self.layers(x)

    return AestheticMLP()


def _preprocess(image: np.ndarray, size: int) -> np.ndarray:
    """CLIP's preprocessing: shorter side to `size` (bicubic), centre crop, normalise; 1×3×size×size."""
    from PIL import Image

    im = Image.fromarray(np.clip(np.asarray(image) * 255 + 0.5, 0, 255).astype(np.uint8))
    w, h = im.size
    s = size / min(w, h)
    im = im.resize((max(size, round(w * s)), max(size, round(h * s))), Image.BICUBIC)
    w, h = im.size
    left, top = (w - size) // 2, (h - size) // 2
    a = np.asarray(im.crop((left, top, left + size, top + size)), dtype=np.float64) / 255.0
    return ((a - _MEAN) / _STD).transpose(2, 0, 1)[None].astype(np.float32)


class Scorer:
    """CLIP (and optionally aesthetic) scores from local model files."""

    def __init__(self, clip_path, aesthetic_path=None):
        import torch
        from transformers import CLIPModel

        from .models import local_model

        # a folder, or a hub id already in the local cache (the same resolution as the diffusion models)
        self.clip_path = Path(clip_path) if Path(clip_path).exists() else local_model(clip_path, "CLIP model")
        if not (self.clip_path / "config.json").is_file():
            raise InputError(
                f"CLIP model folder {str(clip_path)!r} has no config.json: give a local Hugging Face "
                "CLIP folder (models are never downloaded)"
            )
        self.model = CLIPModel.from_pretrained(str(self.clip_path), local_files_only=True).eval()
        self.size = int(self.model.config.vision_config.image_size)
        self.aesthetic = None
        if aesthetic_path is not None:
            p = Path(aesthetic_path)
            if not p.is_file():
                raise InputError(
                    f"aesthetic predictor {str(aesthetic_path)!r} does not exist: give the .pth file"
                )
            state = torch.load(str(p), map_location="cpu", weights_only=True)
            state = state.get("state_dict", state)
            n_in = state["layers.0.weight"].shape[1]
            dim = int(self.model.config.projection_dim)
            if n_in != dim:
                raise InputError(
                    f"aesthetic predictor expects {n_in}-d CLIP embeddings, the CLIP model gives "
                    f"{dim}-d (use the CLIP model it was trained on, ViT-L/14)"
                )
            self.aesthetic = aesthetic_mlp(n_in)
            self.aesthetic.load_state_dict(state)
            self.aesthetic.eval()
        self._tokenizer = None

    @classmethod
    def from_paths(cls, clip=None, aesthetic=None, env=None) -> tuple[Scorer | None, list[str]]:
        """(scorer or None, reasons for the scores that are skipped); paths default to the env variables."""
        env = os.environ if env is None else env
        clip = clip or env.get(CLIP_ENV)
        aesthetic = aesthetic or env.get(AESTHETIC_ENV)
        skipped = []
        if not clip:
            skipped.append(
                f"CLIPScore skipped: no local CLIP model (give --clip-model PATH or set {CLIP_ENV}; "
                "models are never downloaded)"
            )
            if aesthetic:
                skipped.append("aesthetic score skipped: it needs the CLIP model too")
            else:
                skipped.append(
                    f"aesthetic score skipped: no predictor file (give --aesthetic-model PATH or set "
                    f"{AESTHETIC_ENV})"
                )
            return None, skipped
        if not aesthetic:
            skipped.append(
                f"aesthetic score skipped: no predictor file (give --aesthetic-model PATH or set "
                f"{AESTHETIC_ENV})"
            )
        return cls(clip, aesthetic), skipped

    def embed(self, image: np.ndarray) -> np.ndarray:
        """The L2-normalised CLIP image embedding of an sRGB float image."""
        import torch

        with torch.no_grad():
            x = torch.from_numpy(_preprocess(image, self.size))
            out = self.model.get_image_features(pixel_values=x)
            f = out if isinstance(out, torch.Tensor) else out.pooler_output
            f = f / f.norm(dim=-1, keepdim=True)
        return f[0].numpy()

    def embed_text(self, text: str) -> np.ndarray:
        import torch
        from transformers import CLIPTokenizer

        if self._tokenizer is None:
            # from_pretrained(folder): transformers 5's vocab_file= constructor silently ignores the files
            self._tokenizer = CLIPTokenizer.from_pretrained(str(self.clip_path), local_files_only=True)
        tok = self._tokenizer([text], padding=True, truncation=True, return_tensors="pt")
        with torch.no_grad():
            out = self.model.get_text_features(
                input_ids=tok["input_ids"], attention_mask=tok["attention_mask"]
            )
            f = out if isinstance(out, torch.Tensor) else out.pooler_output
            f = f / f.norm(dim=-1, keepdim=True)
        return f[0].numpy()

    def scores(
        self, render: np.ndarray, reference: np.ndarray | None = None, prompt: str | None = None
    ) -> dict:
        """``clip`` (cosine to the reference image), ``clip_text`` (to the prompt), ``aesthetic``."""
        import torch

        e = self.embed(render)
        out = {}
        if reference is not None:
            out["clip"] = float(e @ self.embed(reference))
        if prompt:
            out["clip_text"] = float(e @ self.embed_text(prompt))
        if self.aesthetic is not None:
            with torch.no_grad():
                out["aesthetic"] = float(self.aesthetic(torch.from_numpy(e[None]).float())[0, 0])
        return out
