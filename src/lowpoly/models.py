"""Local model files: diffusion pipelines (SD 1.x/2.x, SDXL) with their depth ControlNets, depth estimators
and CLIP folders — only from what the user gives; nothing is ever downloaded.

A model is given as a folder, a single file (a ``.safetensors`` / ``.ckpt`` checkpoint), or a Hugging Face hub
id (``owner/name``) that is already in the local cache (``HF_HOME`` / ``HF_HUB_CACHE``). Every load passes
``local_files_only=True``, so nothing reaches the network whether or not ``HF_HUB_OFFLINE`` is set. A missing or
wrong model is an `InputError` naming the path and what was expected.

Examples
--------
>>> from lowpoly.errors import InputError
>>> try:
...     local_model("no/such-model-anywhere", "diffusion model")
... except InputError as e:
...     print(str(e).split(":")[0])
diffusion model 'no/such-model-anywhere' is neither a file, a folder nor a hub id in the local cache
"""

from __future__ import annotations

import contextlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError

_HUB_ID = re.compile(r"^[A-Za-z0-9][\w.-]*/[\w.-]+$")
CHECKPOINT_SUFFIXES = (".safetensors", ".ckpt", ".pt", ".pth", ".bin")


def local_model(spec, what: str) -> Path:
    """The local path of a model given as a file, a folder or a cached hub id (`what` names it in errors)."""
    if spec is None or not str(spec).strip():
        raise InputError(f"no {what} given: give a local folder, file or cached hub id")
    p = Path(str(spec)).expanduser()
    if p.exists():
        return p
    if _HUB_ID.match(str(spec)) and not str(spec).startswith((".", "/")):
        from huggingface_hub import snapshot_download

        try:
            with _quiet():
                return Path(snapshot_download(str(spec), local_files_only=True))
        except Exception:  # not in the cache (or a broken cache entry): never fall back to the network
            pass
    raise InputError(
        f"{what} {str(spec)!r} is neither a file, a folder nor a hub id in the local cache: give a local "
        "path (models are never downloaded; fetch it once with `hf download` or git)"
    )


def _read_json(path: Path, missing: str | None = None) -> dict:
    """The JSON file at `path`; with `missing`, a path that is not a file is refused with that message."""
    if missing is not None and not path.is_file():
        raise InputError(missing)
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{str(path)!r} is not a readable JSON file ({e})") from None


@contextlib.contextmanager
def _quiet():
    """No network and no chatter while loading: the hub's offline switch is on (diffusers' single-file loader
    turns ``local_files_only`` off to fetch configs it lacks; offline mode refuses every request), and the
    libraries' progress bars, warnings and notes are silenced."""
    import logging
    import warnings

    import huggingface_hub.constants as hub

    offline = hub.HF_HUB_OFFLINE
    hub.HF_HUB_OFFLINE = True

    names = ("diffusers", "transformers", "huggingface_hub")
    levels = {n: logging.getLogger(n).level for n in names}
    bars = []
    for mod in ("diffusers.utils.logging", "transformers.utils.logging"):
        try:
            lib = __import__(mod, fromlist=["disable_progress_bar"])
        except ImportError:
            continue
        lib.disable_progress_bar()
        bars.append(lib)
    for n in names:
        logging.getLogger(n).setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            yield
    finally:
        hub.HF_HUB_OFFLINE = offline
        for n, lv in levels.items():
            logging.getLogger(n).setLevel(lv)
        for lib in bars:
            lib.enable_progress_bar()


def _need_diffusers():
    try:
        import diffusers  # noqa: F401
        import transformers  # noqa: F401
    except ImportError:
        raise InputError(
            "score distillation needs diffusers and transformers: pip install 'lowpoly[sds]'"
        ) from None


@dataclass
class Diffusion:
    """The parts of a text-to-image pipeline that score distillation uses (text already encoded on demand).

    ``pipe`` keeps the library's pipeline for `encode`; `drop_text_encoders` frees them after encoding."""

    pipe: object
    unet: object
    vae: object
    controlnet: object | None
    alphas_cumprod: object  # (T,) float32 tensor on the device
    prediction_type: str
    xl: bool
    device: object
    dtype: object
    vae_dtype: object
    source: str
    extra: dict = field(default_factory=dict)

    @property
    def native_size(self) -> int:
        """The pixel size the UNet was trained at (sample_size × the VAE's downscale factor)."""
        return int(self.unet.config.sample_size) * self.vae_scale

    @property
    def vae_scale(self) -> int:
        return 2 ** (len(self.vae.config.block_out_channels) - 1)

    @property
    def size_multiple(self) -> int:
        """Image sides must be multiples of this (VAE factor × the UNet's downsamplings)."""
        return self.vae_scale * 2 ** (len(self.unet.config.block_out_channels) - 1)

    def encode(self, prompt: str, negative: str = "") -> dict:
        """Conditional and unconditional text embeddings: {'cond', 'uncond'} (+ 'pooled', 'uncond_pooled'
        for SDXL), in the UNet's dtype on the device."""
        import torch

        if getattr(self.pipe, "text_encoder", None) is None:
            raise RuntimeError("the text encoders were freed (drop_text_encoders): load the models again")
        with torch.no_grad():
            if self.xl:
                c, u, pc, pu = self.pipe.encode_prompt(
                    prompt=prompt,
                    device=self.device,
                    num_images_per_prompt=1,
                    do_classifier_free_guidance=True,
                    negative_prompt=negative,
                )
                return {"cond": c, "uncond": u, "pooled": pc, "uncond_pooled": pu}
            c, u = self.pipe.encode_prompt(prompt, self.device, 1, True, negative)
            return {"cond": c, "uncond": u}

    def xl_time_ids(self, height: int, width: int):
        """SDXL's micro-conditioning (original size, crop (0, 0), target size) for a render of this size."""
        import torch

        ids = [height, width, 0, 0, height, width]
        return torch.tensor([ids], dtype=self.dtype, device=self.device)

    def drop_text_encoders(self) -> None:
        """Free the text encoders' memory once the prompt is encoded (`encode` then no longer works)."""
        for name in ("text_encoder", "text_encoder_2"):
            if getattr(self.pipe, name, None) is not None:
                setattr(self.pipe, name, None)


def _pipeline_classes(xl: bool, control: bool):
    import diffusers as d

    if xl:
        return d.StableDiffusionXLControlNetPipeline if control else d.StableDiffusionXLPipeline
    return d.StableDiffusionControlNetPipeline if control else d.StableDiffusionPipeline


def _load_controlnet(spec, dtype):
    from diffusers import ControlNetModel

    p = local_model(spec, "ControlNet")
    if p.is_file():
        try:
            return ControlNetModel.from_single_file(str(p), torch_dtype=dtype, local_files_only=True)
        except Exception as e:
            raise InputError(
                f"ControlNet {str(spec)!r}: could not read it as a single-file ControlNet checkpoint "
                f"({type(e).__name__}); give a diffusers ControlNet folder (config.json + weights)"
            ) from None
    info = _read_json(
        p / "config.json",
        missing=f"ControlNet {str(spec)!r} is not a diffusers ControlNet folder (no config.json): give the "
        "folder of a depth ControlNet, e.g. one saved by ControlNetModel.save_pretrained",
    )
    kind = info.get("_class_name") or ",".join(info.get("architectures") or [])
    if "ControlNet" not in kind:
        raise InputError(
            f"ControlNet {str(spec)!r}: its config.json describes a {kind or 'non-diffusers'} model"
        )
    try:
        return ControlNetModel.from_pretrained(str(p), torch_dtype=dtype, local_files_only=True)
    except Exception as e:
        raise InputError(
            f"ControlNet {str(spec)!r} could not be loaded: {type(e).__name__}: {_first(e)}"
        ) from None


def _first(e: Exception) -> str:
    text = str(e).strip().splitlines()
    return text[0][:200] if text else ""


def _checkpoint_is_xl(path: Path) -> bool:
    from diffusers.loaders.single_file_utils import infer_diffusers_model_type, load_single_file_checkpoint

    return "xl" in infer_diffusers_model_type(load_single_file_checkpoint(str(path), local_files_only=True))


def load_diffusion(model, controlnet=None, device="cpu", fp16: bool | None = None) -> Diffusion:
    """Load an SD 1.x/2.x or SDXL pipeline (+ a ControlNet) from a folder, a checkpoint file or a cached hub id.

    The ControlNet is `controlnet` if given, else the pipeline folder's own ``controlnet/`` if it has one, else
    none (plain SDS; a depth map then has no effect). `fp16` defaults to True on CUDA; the VAE stays float32
    where its config asks for it (``force_upcast``, SDXL's VAE overflows in half precision)."""
    _need_diffusers()
    with _quiet():
        return _load_diffusion(model, controlnet, device, fp16)


def _load_diffusion(model, controlnet, device, fp16) -> Diffusion:
    import torch

    dev = torch.device(device)
    half = (dev.type == "cuda") if fp16 is None else bool(fp16)
    dtype = torch.float16 if half else torch.float32
    p = local_model(model, "diffusion model")
    cn = None if controlnet is None else _load_controlnet(controlnet, dtype)
    if p.is_file():
        if p.suffix.lower() not in CHECKPOINT_SUFFIXES:
            raise InputError(
                f"diffusion model {str(model)!r} is a {p.suffix or 'suffix-less'} file: give a diffusers "
                f"pipeline folder (with model_index.json) or a checkpoint ({', '.join(CHECKPOINT_SUFFIXES)})"
            )
        try:
            xl = _checkpoint_is_xl(p)
            cls = _pipeline_classes(xl, cn is not None)
            kw = {"controlnet": cn} if cn is not None else {}
            pipe = cls.from_single_file(str(p), torch_dtype=dtype, local_files_only=True, **kw)
        except InputError:
            raise
        except Exception as e:
            why = (
                "its pipeline's config files are not in the local cache"
                if type(e).__name__ in ("LocalEntryNotFoundError", "OfflineModeIsEnabled")
                else f"{type(e).__name__}: {_first(e)}"
            )
            raise InputError(
                f"diffusion checkpoint {str(model)!r} could not be loaded offline ({why}): give a diffusers "
                "pipeline folder (convert the checkpoint once where the configs can be fetched)"
            ) from None
    else:
        info = _read_json(
            p / "model_index.json",
            missing=f"diffusion model {str(model)!r} is not a diffusers pipeline folder (no model_index.json): "
            "give a Stable Diffusion 1.x/2.x or SDXL folder, e.g. one saved by DiffusionPipeline.save_pretrained",
        )
        kind = str(info.get("_class_name", ""))
        if not kind.startswith("StableDiffusion") or not {"unet", "vae", "text_encoder"} <= set(info):
            raise InputError(
                f"diffusion model {str(model)!r} holds a {kind or 'unknown'} pipeline: expected a Stable "
                "Diffusion 1.x/2.x or SDXL text-to-image pipeline (unet, vae, text_encoder)"
            )
        xl = "text_encoder_2" in info or "XL" in kind
        if cn is None and "controlnet" in info and (p / "controlnet" / "config.json").is_file():
            cn = _load_controlnet(p / "controlnet", dtype)
        cls = _pipeline_classes(xl, cn is not None)
        kw = {"controlnet": cn} if cn is not None else {}
        try:
            pipe = cls.from_pretrained(str(p), torch_dtype=dtype, local_files_only=True, **kw)
        except Exception as e:
            raise InputError(
                f"diffusion model {str(model)!r} could not be loaded: {type(e).__name__}: {_first(e)}"
            ) from None
    pipe.to(dev)
    vae = pipe.vae
    vae_dtype = torch.float32 if (half and getattr(vae.config, "force_upcast", False)) else dtype
    if vae_dtype != dtype:
        vae.to(dtype=vae_dtype)
    for part in (pipe.unet, vae, cn):
        if part is not None:
            part.eval().requires_grad_(False)
    for name in ("text_encoder", "text_encoder_2"):
        enc = getattr(pipe, name, None)
        if enc is not None:
            enc.eval().requires_grad_(False)
    sched = pipe.scheduler
    return Diffusion(
        pipe=pipe,
        unet=pipe.unet,
        vae=vae,
        controlnet=cn,
        alphas_cumprod=sched.alphas_cumprod.to(dev, torch.float32),
        prediction_type=str(getattr(sched.config, "prediction_type", "epsilon")),
        xl=xl,
        device=dev,
        dtype=dtype,
        vae_dtype=vae_dtype,
        source=str(model),
    )


def estimate_depth(image, model, device="cpu"):
    """(H, W) float depth in [0, 1] (near = 1, as depth ControlNets expect) of an sRGB float image, from a
    local transformers depth-estimation model (DPT, Depth Anything, ...)."""
    _need_diffusers()
    with _quiet():
        return _estimate_depth(image, model, device)


def _estimate_depth(image, model, device):
    import numpy as np
    import torch
    from transformers import AutoImageProcessor, AutoModelForDepthEstimation

    p = local_model(model, "depth model")
    if not (p.is_dir() and (p / "config.json").is_file()):
        raise InputError(
            f"depth model {str(model)!r} is not a transformers model folder (no config.json): give a local "
            "depth-estimation model such as DPT or Depth Anything"
        )
    try:
        proc = AutoImageProcessor.from_pretrained(str(p), local_files_only=True)
        net = AutoModelForDepthEstimation.from_pretrained(str(p), local_files_only=True).to(device).eval()
    except Exception as e:
        raise InputError(
            f"depth model {str(model)!r} could not be loaded as a depth-estimation model "
            f"(config.json and preprocessor_config.json): {type(e).__name__}: {_first(e)}"
        ) from None
    img = np.clip(np.asarray(image, np.float32), 0, 1)
    u8 = (img * 255 + 0.5).astype(np.uint8)
    with torch.no_grad():
        inputs = {k: v.to(device) for k, v in proc(images=u8, return_tensors="pt").items()}
        d = net(**inputs).predicted_depth
        d = torch.nn.functional.interpolate(d[:, None].float(), size=img.shape[:2], mode="bicubic")[0, 0]
    return normalize_depth(d.cpu().numpy())


def normalize_depth(d):
    """Depth stretched to [0, 1] (a flat map becomes all zero, the 'no structure' input)."""
    import numpy as np

    d = np.asarray(d, np.float64)
    if d.ndim == 3:
        d = d.mean(axis=2)
    if not np.isfinite(d).all():
        raise InputError("the depth map has non-finite values")
    lo, hi = float(d.min()), float(d.max())
    return np.zeros_like(d, np.float32) if hi - lo < 1e-12 else ((d - lo) / (hi - lo)).astype(np.float32)
