"""Frame numbering: which frames of the server are new, and resynchronisation.

The rule (``FrameSequence.admit``):

- a frame numbered above the newest accepted one is accepted (the numbers skipped are
  counted as gaps);
- a frame with the newest number again is a duplicate, dropped;
- a frame numbered below the newest is out of order, dropped; but when ``resync_frames``
  of them arrive in a row (no accepted frame between them), each numbered above the one
  before it, the server's numbering has moved (Motive restarted, or one frame numbered
  far ahead was accepted): the last of them is accepted and becomes the newest. With the
  default 3 at 120 Hz, real frames are used again at most 3 frames (25 ms) after a bogus
  jump, and a single late datagram (the usual reordering on a network) is still dropped.

Only frames that passed the source-address check reach this; it is not a defence against
spoofing, only against a numbering that jumped.
"""

from __future__ import annotations

from enum import Enum
from typing import Final

__all__ = ["RESYNC_FRAMES", "FrameSequence", "Verdict"]

RESYNC_FRAMES: Final = 3


class Verdict(Enum):
    """What to do with one frame."""

    NEW = "new"
    DUPLICATE = "duplicate"
    OUT_OF_ORDER = "out_of_order"
    RESYNC = "resync"  # accepted: the numbering was adopted again from this frame


class FrameSequence:
    """The newest accepted frame number and the counters; owned by the receive thread
    (other threads only read the int counters)."""

    def __init__(self, resync_frames: int = RESYNC_FRAMES) -> None:
        if resync_frames < 2:
            raise ValueError(f"resync_frames must be >= 2 (1 accepts every late frame), got "
                             f"{resync_frames}")  # fmt: skip
        self.resync_frames = resync_frames
        self.newest: int | None = None
        self.gaps = 0
        self.duplicates = 0
        self.out_of_order = 0
        self.resyncs = 0
        self._behind_run = 0
        self._behind_last: int | None = None

    def admit(self, number: int) -> Verdict:
        """Classify frame ``number`` and update the state (see the module's rule)."""
        newest = self.newest
        if newest is None or number > newest:
            if newest is not None:
                self.gaps += number - newest - 1
            self._accept(number)
            return Verdict.NEW
        if number == newest:
            self.duplicates += 1
            return Verdict.DUPLICATE
        ascending = self._behind_last is not None and number > self._behind_last
        self._behind_run = self._behind_run + 1 if ascending else 1
        self._behind_last = number
        if self._behind_run >= self.resync_frames:
            self.resyncs += 1
            self._accept(number)
            return Verdict.RESYNC
        self.out_of_order += 1
        return Verdict.OUT_OF_ORDER

    def _accept(self, number: int) -> None:
        self.newest = number
        self._behind_run = 0
        self._behind_last = None
