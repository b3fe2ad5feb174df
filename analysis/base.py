"""A small analysis base in the style of MDAnalysis' ``AnalysisBase``: prepare / per frame / conclude, a
``results`` object, ``run(start, stop, step)``. It iterates over :mod:`analysis.readers` frames (fast or MDAnalysis
backend), so an analysis is written once for both."""

from __future__ import annotations

import logging
import multiprocessing

import numpy as np
from MDAnalysis.analysis.results import Results

log = logging.getLogger(__name__)


class AnalysisBase:
    """Subclasses implement ``_prepare()``, ``_single_frame(frame)`` and ``_conclude()`` and store their output in
    ``self.results`` (attribute-access dict). ``reader`` is a :class:`analysis.readers.FastDumpReader` or
    :class:`analysis.readers.MDADumpReader`.

    An analysis whose per-frame work is a sum over grains may also implement ``_batch(batch)`` (an
    :class:`analysis.readers.Batch` of many frames, rows in file order) and return True from ``_batched()``: ``run``
    then hands over batches instead of frames, which saves the per-frame array overhead and the sort by atom id.
    Such an analysis can also run split-apply-combine on several processes (``run(n_workers=N)``, as MDAnalysis'
    parallel backends do) if it implements ``_part()`` (its partial result after a share of the frames) and
    ``_combine(parts)`` (the partial results in frame order)."""

    def __init__(self, reader, verbose: bool = False):
        self.reader = reader
        self.verbose = verbose
        self.results = Results()

    def _prepare(self) -> None:  # pragma: no cover - default does nothing
        pass

    def _single_frame(self, frame) -> None:
        raise NotImplementedError

    def _conclude(self) -> None:  # pragma: no cover
        pass

    def _batched(self) -> bool:
        """True to be handed batches of frames (``_batch``) instead of single frames."""
        return False

    def _batch(self, batch) -> None:
        raise NotImplementedError

    def _part(self):
        raise NotImplementedError

    def _combine(self, parts: list) -> None:
        raise NotImplementedError

    def run(self, start: int | None = None, stop: int | None = None, step: int | None = None,
            tmin: int | None = None, n_workers: int = 1) -> "AnalysisBase":
        """Analyse frames ``[start:stop:step]`` of those with time step >= ``tmin``; returns self. ``n_workers`` > 1:
        contiguous shares of the frames on that many processes (batched analyses only)."""
        if not (isinstance(n_workers, (int, np.integer)) and n_workers >= 1):
            raise ValueError(f"n_workers={n_workers!r}: give a whole number of processes >= 1 (e.g. the cores)")
        self.frames_info = self.reader.index.select(start, stop, step, tmin)
        if not self.frames_info:
            raise ValueError(f"no frame of {self.reader.path} selected (tmin={tmin}, start={start}, stop={stop}, "
                             f"step={step}); the dump holds steps {self.reader.index.steps[[0, -1]].tolist()}")
        self.n_frames = len(self.frames_info)
        self.results = Results()
        self.results.report = list(self.reader.report)
        for r in self.reader.report:
            log.warning("%s: %s", self.reader.path, r)
        self._prepare()
        bar = None
        if self.verbose:
            from tqdm import tqdm
            bar = tqdm(total=self.n_frames, desc=type(self).__name__)
        if n_workers > 1 and self._batched() and self.n_frames >= 2:
            shares = [self.frames_info[idx[0]:idx[-1] + 1]
                      for idx in np.array_split(np.arange(self.n_frames), min(n_workers, self.n_frames))]
            # fork: the workers start at once and inherit the imported modules (spawn costs ~1 s of imports)
            ctx = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else None)
            with ctx.Pool(len(shares)) as pool:
                parts = []
                for part, share in zip(pool.imap(_analyse_share, [(self, sh) for sh in shares]), shares):
                    parts.append(part)
                    if bar is not None:
                        bar.update(len(share))
            self._combine(parts)
        elif self._batched():
            for batch in self.reader.batches(self.frames_info):
                self._batch(batch)
                if bar is not None:
                    bar.update(len(batch))
        else:
            for frame in self.reader.frames(self.frames_info):
                self._single_frame(frame)
                if bar is not None:
                    bar.update(1)
        if bar is not None:
            bar.close()
        self._conclude()
        return self


def _analyse_share(job):
    """Worker of ``run(n_workers=...)``: the analysis on its share of the frames, returned as ``_part()``."""
    analysis, share = job
    analysis.frames_info = share
    analysis._prepare()
    for batch in analysis.reader.batches(share):
        analysis._batch(batch)
    return analysis._part()
