"""Staged output of a run: every file is written into a temporary folder beside the output
folder (same filesystem) and moved into place only when the run has finished, so an interrupted
or failed run leaves nothing behind.

    stage = Staging(out, force=False)   # checks at once that `out` can be created and written
    ... write into stage.path ...
    stage.commit(["result.json", "images/a.png", ...])   # result.json moved last
    # or stage.discard() (also what leaving a `with stage:` block by an exception does)

With `force`, committing removes the files an earlier run of this tool wrote there (the previous
result.json lists them: `files` and each result's `visuals`) and nothing else.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path

from . import safe_json


class Staging:
    """A temporary folder for the outputs of one run, committed into `out` at the end.

    Raises (from the constructor) NotADirectoryError when `out` or a parent is a file, and
    PermissionError / OSError when the folder cannot be created or written.
    """

    def __init__(self, out, force: bool = False):
        self.out = Path(out)
        self.force = force
        self._created = []  # folders this run created (removed again when discarded empty)
        for parent in [self.out, *self.out.parents]:
            if parent.exists() and not parent.is_dir():
                raise NotADirectoryError(f"--out {self.out}: {parent} is a file, expected a folder")
        missing = [p for p in [self.out, *self.out.parents] if not p.exists()]
        try:
            for folder in reversed(missing[1:]):  # the parents; `out` itself comes at commit
                folder.mkdir()
                self._created.append(folder)
            if self.out.exists():  # the commit renames into it: it must take a new file
                fd, probe = tempfile.mkstemp(prefix=".grasp-tool-probe-", dir=self.out)
                os.close(fd)
                os.unlink(probe)
            self.path = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.staging-", dir=self.out.parent))
        except OSError as exc:
            self._remove_created()
            raise type(exc)(f"--out {self.out}: cannot write there ({exc.strerror or exc})") from None

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is not None:
            self.discard()
        return False

    def discard(self) -> None:
        """Remove the staging folder and the folders this run created."""
        shutil.rmtree(self.path, ignore_errors=True)
        self._remove_created()

    def _remove_created(self):
        for folder in reversed(self._created):
            try:
                folder.rmdir()
            except OSError:
                pass
        self._created = []

    def commit(self, names) -> None:
        """Move the staged files `names` (relative paths) into `out`, result.json last; with
        `force`, first remove what an earlier run listed and this run does not write. A Ctrl-C
        during the moves is held until they are done (then raised)."""
        names = list(names)
        interrupted = []
        restore = None
        if threading.current_thread() is threading.main_thread():
            restore = signal.signal(signal.SIGINT, lambda *_: interrupted.append(True))
        try:
            self.out.mkdir(exist_ok=True)
            stale = self._previous_files() - set(names) if self.force else set()
            for name in sorted(names, key=lambda n: n == "result.json"):
                target = self.out / name
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(self.path / name, target)
            for name in sorted(stale):
                try:
                    (self.out / name).unlink()
                except FileNotFoundError:
                    pass
            for folder in {(self.out / n).parent for n in stale}:
                if folder != self.out:
                    try:
                        folder.rmdir()  # only when empty: a user's own file keeps it
                    except OSError:
                        pass
            shutil.rmtree(self.path, ignore_errors=True)
            self._created = []
        finally:
            if restore is not None:
                signal.signal(signal.SIGINT, restore)
        if interrupted:
            raise KeyboardInterrupt

    def _previous_files(self) -> set:
        """Files an earlier run wrote into `out`, as its result.json lists them (relative paths
        inside `out` only)."""
        try:
            doc = safe_json.loads((self.out / "result.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return set()
        if not isinstance(doc, dict) or not str(doc.get("schema", "")).startswith("urn:grasp-tool:result-"):
            return set()
        listed = []
        files = doc.get("files")
        if isinstance(files, dict):
            listed += files.values()
        for entry in doc.get("results") or []:
            visuals = entry.get("visuals") if isinstance(entry, dict) else None
            if isinstance(visuals, dict):
                listed += [i.get("path") for i in visuals.get("images") or [] if isinstance(i, dict)]
                listed.append(visuals.get("glb"))
        out = self.out.resolve()
        names = set()
        for name in listed:
            if isinstance(name, str) and name:
                path = (out / name).resolve()
                if out in path.parents:  # never anything outside the folder
                    names.add(path.relative_to(out).as_posix())
        return names
