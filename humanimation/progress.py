"""Terminal progress for the reconstruction (a tqdm bar on stderr).

:func:`humanimation.reconstruct.reconstruct` reports its steps through a
``progress(stage, done, total)`` callback; :class:`ReconstructionBar` turns
them into one bar: the near/far choices, then each iteration of the
sequence fit (at most ``total``; a fit that converges early jumps to the end).
"""

from __future__ import annotations


class ReconstructionBar:
    """Use as ``with ReconstructionBar(disable=quiet) as bar: reconstruct(..., progress=bar)``."""

    def __init__(self, *, disable: bool = False, desc: str = "reconstruct"):
        from tqdm.auto import tqdm
        self._bar = tqdm(total=1, desc=desc, unit="step", disable=disable, leave=False)
        self._desc = desc
        self.stages: list[tuple[str, int, int]] = []     # what was reported, in order

    def __call__(self, stage: str, done: int, total: int) -> None:
        self.stages.append((stage, int(done), int(total)))
        if stage == "fit":
            self._bar.total = 1 + int(total)
            self._bar.n = 1 + int(done)
            self._bar.set_description(f"{self._desc}: fit {done}/{total}")
        else:
            self._bar.n = max(self._bar.n, 1)
            self._bar.set_description(f"{self._desc}: {stage}")
        self._bar.refresh()

    def __enter__(self) -> "ReconstructionBar":
        return self

    def __exit__(self, *exc) -> None:
        if exc[0] is None:
            self._bar.n = self._bar.total
            self._bar.refresh()
        self._bar.close()
