"""Tiny random diffusion models built offline from configs, standing in for real weights in tests and benchmarks:
a Stable Diffusion ControlNet pipeline (UNet, ControlNet, VAE, CLIP text encoder, tokenizer), an SDXL one, a DPT
depth estimator and a CLIP model. Nothing is downloaded; each builds in well under a second once the libraries
are imported."""

from __future__ import annotations

import json
from pathlib import Path

VOCAB = {
    "<|startoftext|>": 0,
    "<|endoftext|>": 1,
    "a</w>": 2,
    "c": 3,
    "a": 4,
    "t</w>": 5,
    "ca": 6,
    "cat</w>": 7,
    "o": 8,
    "d": 9,
    "g</w>": 10,
    "do": 11,
    "dog</w>": 12,
}
MERGES = "#version: 0.2\nc a\nca t</w>\nd o\ndo g</w>\n"
MAX_TOKENS = 16


def tokenizer(folder: Path):
    """A CLIP tokenizer from a folder with vocab.json + merges.txt (transformers 5 ignores the files when
    they are passed to the constructor: from_pretrained(folder) is the way that reads them)."""
    from transformers import CLIPTokenizer

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "vocab.json").write_text(json.dumps(VOCAB))
    (folder / "merges.txt").write_text(MERGES)
    (folder / "tokenizer_config.json").write_text(json.dumps({"model_max_length": MAX_TOKENS}))
    return CLIPTokenizer.from_pretrained(str(folder), local_files_only=True)


def _text_config(**kw):
    from transformers import CLIPTextConfig

    return CLIPTextConfig(
        vocab_size=len(VOCAB),
        hidden_size=16,
        intermediate_size=32,
        num_hidden_layers=1,
        num_attention_heads=2,
        max_position_embeddings=MAX_TOKENS,
        bos_token_id=0,
        eos_token_id=1,
        **kw,
    )


def _unet_kw(xl: bool) -> dict:
    kw = dict(
        block_out_channels=(16, 32),
        layers_per_block=1,
        down_block_types=("DownBlock2D", "CrossAttnDownBlock2D"),
        cross_attention_dim=32 if xl else 16,
        attention_head_dim=2,
        norm_num_groups=8,
    )
    if xl:  # SDXL's micro-conditioning: pooled text (16) + 6 time ids × 8
        kw.update(
            addition_embed_type="text_time",
            addition_time_embed_dim=8,
            projection_class_embeddings_input_dim=64,
        )
    return kw


def _scheduler(prediction_type: str = "epsilon"):
    from diffusers import DDIMScheduler

    return DDIMScheduler(
        beta_start=0.00085,
        beta_end=0.012,
        beta_schedule="scaled_linear",
        clip_sample=False,
        set_alpha_to_one=False,
        prediction_type=prediction_type,
    )


def _parts(xl: bool):
    """UNet, ControlNet and VAE (SDXL's VAE keeps float32 under fp16, as the real one must)."""
    from diffusers import AutoencoderKL, ControlNetModel, UNet2DConditionModel

    kw = _unet_kw(xl)
    unet = UNet2DConditionModel(
        sample_size=16,
        in_channels=4,
        out_channels=4,
        up_block_types=("CrossAttnUpBlock2D", "UpBlock2D"),
        **kw,
    )
    cn = ControlNetModel(in_channels=4, conditioning_embedding_out_channels=(8, 16), **kw)
    vae = AutoencoderKL(
        block_out_channels=(16, 32),
        in_channels=3,
        out_channels=3,
        latent_channels=4,
        down_block_types=("DownEncoderBlock2D",) * 2,
        up_block_types=("UpDecoderBlock2D",) * 2,
        norm_num_groups=8,
        sample_size=32,
        force_upcast=xl,
    )
    return unet, cn, vae


def build_sd(root: Path, seed: int = 0, prediction_type: str = "epsilon") -> dict[str, Path]:
    """An SD-1.x-style ControlNet pipeline folder (32 px native) and a separate ControlNet folder."""
    import torch
    from diffusers import StableDiffusionControlNetPipeline
    from transformers import CLIPTextModel

    root = Path(root)
    torch.manual_seed(seed)
    unet, cn, vae = _parts(False)
    pipe = StableDiffusionControlNetPipeline(
        vae=vae,
        text_encoder=CLIPTextModel(_text_config()),
        tokenizer=tokenizer(root / "_tokenizer"),
        unet=unet,
        controlnet=cn,
        scheduler=_scheduler(prediction_type),
        safety_checker=None,
        feature_extractor=None,
        requires_safety_checker=False,
    )
    pipe.save_pretrained(str(root / "sd"))
    cn.save_pretrained(str(root / "controlnet"))
    return {"model": root / "sd", "controlnet": root / "controlnet"}


def build_sdxl(root: Path, seed: int = 0) -> dict[str, Path]:
    """An SDXL-style ControlNet pipeline folder: two text encoders, pooled-text and time-id conditioning."""
    import torch
    from diffusers import EulerDiscreteScheduler, StableDiffusionXLControlNetPipeline
    from transformers import CLIPTextModel, CLIPTextModelWithProjection

    root = Path(root)
    torch.manual_seed(seed)
    unet, cn, vae = _parts(True)
    tok = tokenizer(root / "_tokenizer")
    pipe = StableDiffusionXLControlNetPipeline(
        vae=vae,
        text_encoder=CLIPTextModel(_text_config()),
        text_encoder_2=CLIPTextModelWithProjection(_text_config(projection_dim=16)),
        tokenizer=tok,
        tokenizer_2=tok,
        unet=unet,
        controlnet=cn,
        scheduler=EulerDiscreteScheduler(beta_start=0.00085, beta_end=0.012, beta_schedule="scaled_linear"),
    )
    pipe.save_pretrained(str(root / "sdxl"))
    return {"model": root / "sdxl"}


def build_dpt(root: Path, seed: int = 0) -> Path:
    """A tiny random DPT depth-estimation folder (config, weights, image processor)."""
    import torch
    from transformers import DPTConfig, DPTForDepthEstimation, DPTImageProcessor

    root = Path(root)
    torch.manual_seed(seed)
    cfg = DPTConfig(
        hidden_size=16,
        num_hidden_layers=4,
        num_attention_heads=2,
        intermediate_size=32,
        image_size=32,
        patch_size=8,
        backbone_out_indices=[0, 1, 2, 3],
        neck_hidden_sizes=[8, 8, 8, 8],
        fusion_hidden_size=8,
        head_in_index=-1,
    )
    folder = root / "dpt"
    DPTForDepthEstimation(cfg).save_pretrained(str(folder))
    DPTImageProcessor(size={"height": 32, "width": 32}, keep_aspect_ratio=False).save_pretrained(str(folder))
    return folder
