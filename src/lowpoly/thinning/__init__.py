"""Interactive adaptive thinning (002_89e721a3c6d7de8c.txt): rank superpixel-junction candidates once by
greedy point removal (`rank`), then mesh any vertex or face count in milliseconds (`Ranking.mesh`)."""

from .ranking import Ranking, load_weights, rank

__all__ = ["Ranking", "rank", "load_weights"]
