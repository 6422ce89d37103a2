"""The results folder of a sweep: ``config.json`` and ``results.jsonl``, one line per trial.

Each finished trial is appended as one line, flushed and fsynced before the next, so a
sweep killed at any moment keeps every trial that finished; the line being written when it
died (a torn last line) is dropped on reading and cut off before the next append. A rerun
with the same configuration runs only the trials missing from the file; another
configuration in the same folder is refused (a folder holds one sweep).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from craft_ui.bench.trial import TrialResult
from craft_ui.errors import ParamError

RESULTS = "results.jsonl"
CONFIG = "config.json"
_LOCK = ".lock"


def read_results(out: Path) -> list[TrialResult]:
    """The trials recorded in ``out/results.jsonl``, in file order (a torn last line is
    left out).

    Raises:
        ParamError: no results file, or a line other than the last is not a trial.
    """
    path = out / RESULTS
    if not path.is_file():
        raise ParamError(f"{path} does not exist; run `craft-ui bench --out {out}` first")
    return [r for _, r in _parse(path.read_bytes(), path)]


def _parse(raw: bytes, path: Path) -> list[tuple[int, TrialResult]]:
    """(byte offset after the line, result) of every line that ends in a newline; a tail
    without one is the line a kill interrupted (a record is written with its newline in one
    write), and is left out."""
    out: list[tuple[int, TrialResult]] = []
    pos = 0
    n = 0
    while (nl := raw.find(b"\n", pos)) >= 0:
        n += 1
        line = raw[pos:nl]
        pos = nl + 1
        if not line.strip():
            continue
        try:
            out.append((pos, TrialResult.from_json(json.loads(line))))
        except (ValueError, KeyError, TypeError) as err:
            raise ParamError(f"{path}:{n}: not a trial record ({err}); remove that line") from None
    return out


def _config_diff(old: dict[str, Any], new: dict[str, Any]) -> str:
    keys = sorted(set(old) | set(new))
    diffs = [
        f"{k} {json.dumps(old.get(k))} → {json.dumps(new.get(k))}"
        for k in keys
        if old.get(k) != new.get(k)
    ]
    return "; ".join(diffs)


class ResultsStore:
    """An open results folder (one writer at a time): the trials done, and an append."""

    def __init__(self, out: Path, lock: IO[bytes], done: dict[str, TrialResult]) -> None:
        self.out = out
        self._lock = lock
        self.done = done
        self._fh: IO[bytes] | None = None

    @classmethod
    @contextlib.contextmanager
    def open(cls, out: Path, config: dict[str, Any]) -> Iterator[ResultsStore]:
        """Open ``out`` for the sweep ``config``: create it, or resume it when it holds the
        same configuration.

        Raises:
            ParamError: ``out`` holds another configuration, results without a
                configuration, or another sweep is writing to it.
        """
        out.mkdir(parents=True, exist_ok=True)
        lock = (out / _LOCK).open("wb")
        try:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise ParamError(
                    f"another bench is writing to {out}; wait for it or use another --out"
                ) from None
            store = cls(out, lock, cls._load(out, config))
            try:
                yield store
            finally:
                store._close()
        finally:
            lock.close()

    @staticmethod
    def _load(out: Path, config: dict[str, Any]) -> dict[str, TrialResult]:
        cfg_path = out / CONFIG
        res_path = out / RESULTS
        if cfg_path.is_file():
            try:
                old = json.loads(cfg_path.read_text(encoding="utf-8"))
            except ValueError:
                raise ParamError(
                    f"{cfg_path} is not JSON; remove {out} or use another --out"
                ) from None
            if old != config:
                raise ParamError(
                    f"{out} holds a sweep with another configuration ({_config_diff(old, config)}); "
                    "rerun with its arguments to resume, or use another --out"
                )
        elif res_path.exists():
            raise ParamError(
                f"{res_path} has no {CONFIG} beside it; remove it or use another --out"
            )
        else:
            tmp = cfg_path.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(config, indent=1, sort_keys=True) + "\n", encoding="utf-8")
            os.replace(tmp, cfg_path)
        done: dict[str, TrialResult] = {}
        if res_path.exists():
            raw = res_path.read_bytes()
            parsed = _parse(raw, res_path)
            end = raw.rfind(b"\n") + 1
            if end < len(raw):
                # Cut the torn line off so that the next append starts a line of its own.
                with res_path.open("r+b") as fh:
                    fh.truncate(end)
                    fh.flush()
                    os.fsync(fh.fileno())
            for _, r in parsed:
                done.setdefault(r.key, r)
        return done

    def append(self, result: TrialResult) -> None:
        """Record a finished trial: one line, on disk before this returns."""
        if self._fh is None:
            self._fh = (self.out / RESULTS).open("ab")
        line = json.dumps(result.to_json(), separators=(",", ":"), ensure_ascii=False) + "\n"
        self._fh.write(line.encode("utf-8"))
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.done.setdefault(result.key, result)

    def _close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None
