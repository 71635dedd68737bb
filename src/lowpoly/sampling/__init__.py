"""Sampling: where vertices go. Density maps (`saliency`) and point sets drawn from them (`points`)."""

from .points import border_count, border_points, sample_points
from .saliency import edge_map, image_signature

__all__ = ["image_signature", "edge_map", "sample_points", "border_points", "border_count"]
