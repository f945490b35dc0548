"""``on_grid``: a frame as the wire contract carries it (the simulator calls it before emitting).

Scaled floats rounded to the DBC's grid (and saturated to the signal range), wrapping counters
taken modulo their width, so that ``decode(encode(on_grid(frame))) == on_grid(frame)`` exactly in
every format.
"""

from __future__ import annotations

from .can_codec import on_grid

__all__ = ["on_grid"]
