"""Inputs that reach every node: what a ``convert`` task reads, checked or shipped where it runs.

The converting process (the *driver*) describes each input once (:func:`input_spec`): the path as
given, the absolute path (relative paths are resolved here, on the driver, before any task is
sent: a worker runs in another directory), and the files its reader opens with their sizes — the
file, the other files of a MediaPipe trial and the sidecars named after it (speech, a BVH mapping),
or every file of a folder (rosbag2, OpenPose JSON), and a file its options name (BVH ``--mapping``).

Where the task runs, :func:`convert_input_task` opens the input at the driver's absolute path when
that node sees every one of those files with the driver's sizes. Otherwise the input's bytes
travel: the driver puts them, in chunks of :data:`CHUNK_BYTES`, into the executor's object store
(:meth:`~gesturedata.executors.Executor.put`; Ray's, for a cluster), and the task writes them into
a private temporary folder on its node, at the same relative layout, converts that copy, and
rewrites the copy's paths in its warnings and errors back to the driver's. Which inputs travel is
the driver's choice (:func:`plan_shipping`): ``"auto"`` probes every node with CPUs once
(:meth:`~gesturedata.executors.Executor.each_node`) and ships the inputs some node cannot see;
``"always"`` ships every input; ``"never"`` none.

A task that finds its input unreadable on its node and has no bytes raises
:class:`InputUnreachableError` naming the node: an infrastructure failure, which ``convert``
turns into a failed run with nothing published (unless asked to skip such inputs), never into a
dataset of the recordings that happened to land on the other nodes.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gesturedata.executors import Blob, Executor, ExecutorError, call_captured, node_name

__all__ = [
    "CHUNK_BYTES",
    "SHIP_INPUTS",
    "UNREACHABLE",
    "InputSpec",
    "InputTask",
    "InputTasks",
    "InputUnreachableError",
    "convert_input_task",
    "input_spec",
    "plan_shipping",
    "visible",
]

SHIP_INPUTS = ("auto", "always", "never")
"""The choices of ``ship_inputs`` (``--ship-inputs``)."""

CHUNK_BYTES = 64 * 2**20
"""Bytes per object of a shipped file (a file travels as several objects, never one huge one)."""

UNREACHABLE = "InputUnreachableError"
""":attr:`~gesturedata.executors.TaskError.kind` of a task whose node cannot read its input."""

_SIDECARS = ("bvh-mapping.toml",)
_MEDIAPIPE_TAILS = ("_body_world", "_hands_world", "_body", "_hands")


class InputUnreachableError(ExecutorError):
    """A node cannot read an input that the converting process can (missing there, another
    size, unreadable), or a shipped input could not be written on the node."""


@dataclass(frozen=True)
class InputSpec:
    """One input as the driver sees it.

    Attributes
    ----------
    given
        The path as the user gave it (messages and warnings name it so).
    path
        Its absolute path on the driver.
    members
        ``(absolute path, size in bytes)`` of every file its reader opens (empty when the input
        does not exist on the driver: then the reader's own error says so, on any node).
    is_dir
        True for a folder input (a rosbag2 bag, an OpenPose JSON folder).
    """

    given: str
    path: str
    members: tuple[tuple[str, int], ...]
    is_dir: bool

    @property
    def size(self) -> int:
        """Bytes of all its files."""
        return sum(n for _, n in self.members)


def _stem(p: Path) -> str:
    stem = p.name if p.is_dir() or p.suffix == "" else p.stem
    for tail in _MEDIAPIPE_TAILS:
        if stem.endswith(tail) and len(stem) > len(tail):
            return stem[: -len(tail)]
    return stem


def _members(p: Path) -> list[Path]:
    """The files a reader of ``p`` opens (module docstring): a folder's files, and beside a
    file or folder the files named after it (its trial's other files, speech sidecars)."""
    if p.name == "metadata.yaml":  # a rosbag2 bag named by its metadata: the whole folder
        return _members(p.parent)
    out = {f for f in p.rglob("*") if f.is_file()} if p.is_dir() else set()
    if p.is_file():
        out.add(p)
    folder, stem = p.parent, _stem(p)
    if folder.is_dir():
        for f in folder.iterdir():
            named = f.name.startswith(f"{stem}.") or f.name.startswith(f"{stem}_")
            if (named or f.name in _SIDECARS) and f.is_file():
                out.add(f)
    return sorted(out)


def input_spec(path: Path, extra: Sequence[Path] = ()) -> InputSpec:
    """Describe ``path`` (relative to this process's working directory) for a task.

    Parameters
    ----------
    path
        An input as :func:`~gesturedata.dataset._inputs.expand_inputs` gives it.
    extra
        Further files its task reads, wherever they are (a BVH ``--mapping`` file): checked on
        every node and shipped with the input like its own files; the task's arguments that
        name one are pointed at the copy (:func:`convert_input_task`).

    Returns
    -------
    InputSpec
        Its given and absolute paths and the files (with sizes) its reader opens.
    """
    absolute = Path(os.path.abspath(path))
    members = []
    files = _members(absolute)
    files += sorted({Path(os.path.abspath(f)) for f in extra} - set(files))
    for f in files:
        try:
            members.append((str(f), f.stat().st_size))
        except OSError:
            continue  # vanished or unreadable here: the reader says so where it runs
    return InputSpec(str(path), str(absolute), tuple(members), absolute.is_dir())


def _unseen(spec: InputSpec) -> str | None:
    """Why this node cannot read ``spec`` as the driver does, or None when it can."""
    if spec.is_dir and not os.path.isdir(spec.path):
        return f"the folder {spec.path} does not exist here"
    for f, size in spec.members:
        try:
            here = os.stat(f).st_size
        except OSError as err:
            return f"{f}: {err.strerror or err}"
        if here != size:
            return f"{f} has {here} bytes here, {size} where convert runs"
    return None


def visible(specs: Sequence[InputSpec]) -> list[bool]:
    """For each input: whether this node sees all of its files with the driver's sizes (the
    probe :func:`plan_shipping` runs on every node)."""
    return [_unseen(s) is None for s in specs]


def plan_shipping(executor: Executor, specs: Sequence[InputSpec], mode: str) -> list[bool]:
    """Which inputs travel as bytes (module docstring).

    Parameters
    ----------
    executor
        Where the tasks run.
    specs
        The inputs.
    mode
        ``"auto"``, ``"always"`` or ``"never"``.

    Returns
    -------
    list of bool
        True for each input to ship.

    Raises
    ------
    ExecutorError
        For an unknown ``mode``.
    """
    if mode not in SHIP_INPUTS:
        raise ExecutorError(
            f"ship_inputs must be one of {', '.join(SHIP_INPUTS)}, got {mode!r}",
            field="ship_inputs",
            value=mode,
        )
    if mode != "auto":
        return [mode == "always" and bool(s.members) for s in specs]
    seen = executor.each_node(visible, list(specs))
    return [bool(s.members) and not all(v[i] for v in seen.values()) for i, s in enumerate(specs)]


@dataclass(frozen=True)
class InputTask:
    """What a task gets: the input, its bytes when shipped (per member file, its chunks) and
    the work to do on the local copy, ``work((local path, *args))``."""

    spec: InputSpec
    blobs: tuple[tuple[Blob, ...], ...] | None
    work: Callable[[Any], Any]
    args: tuple[Any, ...]


class InputTasks(Sequence[InputTask]):
    """The tasks of a conversion, made when the executor submits them: a shipped input's bytes
    are put into the object store then (a window of tasks at a time), not all at the start."""

    def __init__(
        self,
        executor: Executor,
        specs: Sequence[InputSpec],
        ship: Sequence[bool],
        work: Callable[[Any], Any],
        args: Sequence[tuple[Any, ...]],
    ) -> None:
        self._ex, self._specs, self._ship, self._work, self._args = (
            executor,
            specs,
            ship,
            work,
            args,
        )

    def __len__(self) -> int:
        return len(self._specs)

    def __getitem__(self, i: int) -> InputTask:  # type: ignore[override]
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        spec = self._specs[i]
        blobs = None
        if self._ship[i]:
            blobs = tuple(tuple(self._ex.put(c) for c in _chunks(f)) for f, _ in spec.members)
        return InputTask(spec, blobs, self._work, self._args[i])


def _chunks(path: str) -> Iterator[bytes]:
    with open(path, "rb") as fh:
        while chunk := fh.read(CHUNK_BYTES):
            yield chunk


def convert_input_task(task: InputTask) -> Any:
    """Executor task: ``task.work`` on the input, read where it is or from its shipped bytes.

    Raises
    ------
    InputUnreachableError
        When this node cannot read the input and it was not shipped, or its bytes cannot be
        written here; the message names the node.
    """
    spec = task.spec
    if task.blobs is None:
        why = _unseen(spec)
        if why is not None:
            raise InputUnreachableError(
                f"{spec.given} cannot be read on node {node_name()}: {why} (convert sees it); "
                "put the recordings where every node sees them at the same path, or let "
                "convert ship them (--ship-inputs auto or always)",
                path=spec.given,
                field="node",
            )
        return _renamed(task.work, (spec.path, *task.args), spec.path, spec.given)
    with tempfile.TemporaryDirectory(prefix="gesturedata-input-") as tmp:
        local = _materialise(Path(tmp), spec, task.blobs)
        moved = {f: str(_mirror(Path(tmp), f)) for f, _ in spec.members if f != spec.path}
        args = _relocated(task.args, moved)
        value = _renamed(task.work, (local, *args), local, spec.given, tmp)
        return _unmirrored(value, tmp)


def _relocated(obj: Any, moved: dict[str, str]) -> Any:
    """``obj`` with each string that names a shipped file (``moved``: driver path -> copy)
    replaced by the copy's path, in tuples, lists, dicts and dataclasses (the task's options:
    a BVH ``mapping`` file); anything else kept as it is."""
    if isinstance(obj, str):
        return moved.get(obj, obj)
    if isinstance(obj, tuple | list):
        return type(obj)(_relocated(v, moved) for v in obj)
    if isinstance(obj, dict):
        return {k: _relocated(v, moved) for k, v in obj.items()}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        fields = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.init}
        return dataclasses.replace(obj, **{k: _relocated(v, moved) for k, v in fields.items()})
    return obj


def _mirror(root: Path, path: str) -> Path:
    return root / Path(path).relative_to(Path(path).anchor)


def _materialise(root: Path, spec: InputSpec, blobs: tuple[tuple[Blob, ...], ...]) -> str:
    """Write the shipped files under ``root`` at their absolute layout; the input's copy."""
    try:
        if spec.is_dir:
            _mirror(root, spec.path).mkdir(parents=True, exist_ok=True)
        for (member, _), chunks in zip(spec.members, blobs, strict=True):
            out = _mirror(root, member)
            out.parent.mkdir(parents=True, exist_ok=True)
            with open(out, "wb") as fh:
                for blob in chunks:
                    fh.write(blob.get())
    except Exception as err:  # an object lost with its node, a full disk: the run's, not the file's
        raise InputUnreachableError(
            f"{spec.given} could not be copied to node {node_name()}: {type(err).__name__}: {err}",
            path=spec.given,
            field="node",
        ) from err
    return str(_mirror(root, spec.path))


def _renamed(
    work: Callable[[Any], Any], args: tuple[Any, ...], local: str, given: str, root: str = ""
) -> Any:
    """``work(args)``, with ``local`` (and its folder) written as ``given`` (and its folder) in
    the warnings and the error it raises: what a local run of ``given`` would say; the other
    copies under ``root`` (a mapping file) as the driver's absolute paths."""
    local_dir, given_dir = os.path.dirname(local), os.path.dirname(given)
    pairs = [(local, given), (local_dir + os.sep, given_dir + os.sep if given_dir else "")]
    if root:
        pairs.append((root + os.sep, os.sep))

    def rename(text: str) -> str:
        for old, new in pairs:
            if old != new:
                text = text.replace(old, new)
        return text

    call = call_captured(work, args)
    err = call.error
    if err is not None:
        message = getattr(err, "message", None)
        if isinstance(message, str):  # a GestureDataError: its message is what it says
            err.message = rename(message)  # type: ignore[attr-defined]
            err.args = (err.message, *err.args[1:])  # type: ignore[attr-defined]
    for w in call.caught:  # into the caller's record (the executor's), renamed
        warnings.warn_explicit(rename(str(w.message)), w.category, w.filename, w.lineno)
    if err is not None:
        raise err
    return call.value


def _unmirrored(value: Any, root: str) -> Any:
    """``value`` with the copy's paths in its dicts (a source's sidecar paths) turned back into
    the driver's: a tuple's dicts, lists and strings rewritten, anything else kept as it is."""

    def walk(obj: Any) -> Any:
        if isinstance(obj, str):
            return obj[len(root) :] if obj.startswith(root + os.sep) else obj
        if isinstance(obj, dict):
            return {k: walk(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [walk(v) for v in obj]
        return obj

    if isinstance(value, tuple):
        return tuple(walk(v) if isinstance(v, dict | list) else v for v in value)
    return value
