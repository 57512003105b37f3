"""Writing a dataset folder one recording at a time (the layout of :mod:`.folder`).

:func:`streaming_dataset` opens the hidden temporary folder beside the target (as
:func:`gesturedata.util.files.atomic_dir`); each :meth:`DatasetStream.add` cuts one recording's
units and spills its frames and units to parquet files there, keeping only counts in memory;
:meth:`DatasetStream.finish` writes ``manifest.json`` and concatenates the spilled parts into
``frames.parquet`` and ``units.parquet`` (polars' streaming engine: memory bounded by a part, not
by the dataset) before the folder is renamed into place (with ``force``: swapped with the old
dataset in one atomic step where the system allows it, so a kill at any instant leaves the
complete old or the complete new dataset). The bytes depend only on the recordings and their
order. A write the operating system refuses (permission denied, no space left, read-only file
system, a file where a folder should be; also as polars reports it) is an
:class:`~gesturedata.errors.OutputError` naming the target, with nothing left behind.
"""

from __future__ import annotations

import contextlib
import json
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import polars as pl

from gesturedata.dataset import folder as _folder
from gesturedata.dataset._parquet import DATASET_FORMAT, frames_table, units_table
from gesturedata.dataset.folder import DatasetRecording, check_next_recording, recording_entry
from gesturedata.dataset.units import cut_units
from gesturedata.errors import DatasetError
from gesturedata.util.files import atomic_dir, open_output
from gesturedata.util.json_round import json_default

__all__ = ["DatasetStream", "merge_parts", "streaming_dataset"]

_SPILL = ".parts"


class DatasetStream:
    """The recordings of a dataset being written, added one at a time, in dataset order.

    Parameters
    ----------
    tmp
        The hidden folder that becomes the dataset.
    unit_length, stride
        Unit length L and stride, frames.
    """

    def __init__(self, tmp: Path, *, unit_length: int, stride: int) -> None:
        self.tmp = tmp
        self.unit_length = int(unit_length)
        self.stride = int(stride)
        self._spill = tmp / _SPILL
        self._spill.mkdir()
        self._frames: list[Path] = []
        self._units: list[Path] = []
        self._names: set[str] = set()
        self.joints: tuple[str, ...] | None = None
        self.robot: str | None = None
        self.rates: set[float] = set()
        self.sources: list[dict[str, Any]] = []
        self.recordings: list[dict[str, Any]] = []
        self.speakers: set[str] = set()
        self.n_frames = 0
        self.n_units = 0
        self.clipped: dict[str, int] = {}

    def add(self, rec: DatasetRecording, frames_part: bytes | None = None) -> dict[str, Any]:
        """Spill one recording; returns its manifest entry (frames, segments, units, ...).
        ``frames_part``: the recording's frames table already encoded
        (:func:`~gesturedata.dataset._parquet.frames_part` of ``rec``), written as it is.

        Raises
        ------
        DatasetError
            For a name already added, or another robot or joint set than the first recording's.
        """
        t = rec.trajectory
        if self.joints is None or self.robot is None:  # the first recording (no names yet)
            self.joints, self.robot = t.joints, t.robot
            self.clipped = dict.fromkeys(t.joints, 0)
        check_next_recording(rec, self._names, self.joints, self.robot)
        self._names.add(rec.name)
        units, dropped = cut_units(
            t, length=self.unit_length, stride=self.stride, recording=rec.name, speaker=rec.speaker
        )
        k = len(self._frames)
        frames_path = self._spill / f"frames-{k:07d}.parquet"
        units_path = self._spill / f"units-{k:07d}.parquet"
        if frames_part is None:
            with open_output(frames_path) as fh:
                frames_table(rec).write_parquet(fh)
        else:
            frames_path.write_bytes(frames_part)
        ut = units_table(units)
        first = self.n_units
        ut = ut.with_columns(
            pl.int_range(first, first + ut.height, dtype=pl.Int64).alias("unit_id")
        )
        with open_output(units_path) as fh:
            ut.write_parquet(fh)
        self._frames.append(frames_path)
        self._units.append(units_path)
        if t.n_frames > 1:
            self.rates.add(round(t.rate_hz(), 6))
        if t.clipped is not None:
            for j, name in enumerate(t.joints):
                self.clipped[name] += int(t.clipped[:, j].sum())
        entry = recording_entry(rec, units, dropped)
        self.recordings.append(entry)
        self.sources.append({"name": rec.name, "speaker": rec.speaker, **rec.source})
        self.speakers.add(rec.speaker)
        self.n_frames += t.n_frames
        self.n_units += units.n_units
        return entry

    def finish(self, params: dict[str, Any], extra: dict[str, Any] | None = None) -> None:
        """Write ``manifest.json``, ``frames.parquet`` and ``units.parquet`` from the parts.

        ``params`` are the conversion parameters (``rate_hz`` among them sets the manifest's
        rate); ``extra`` adds top-level manifest entries (e.g. the conversion's warnings).
        """
        from gesturedata import __version__

        if not self.recordings:
            raise DatasetError("no recordings to write into the dataset", field="recordings")
        rate_hz = float(next(iter(self.rates))) if len(self.rates) == 1 else float("nan")
        if "rate_hz" in params:
            rate_hz = float(params["rate_hz"])
        manifest = {
            "format": DATASET_FORMAT,
            "gesturedata_version": __version__,
            "robot": self.robot,
            "joints": list(self.joints or ()),
            "rate_hz": rate_hz,
            "unit_length": self.unit_length,
            "stride": self.stride,
            "counts": {
                "recordings": len(self.recordings),
                "speakers": len(self.speakers),
                "frames": self.n_frames,
                "segments": int(sum(r["segments"] for r in self.recordings)),
                "units": self.n_units,
                "dropped_tail_frames": int(sum(r["dropped_tail_frames"] for r in self.recordings)),
                "clipped_frames": self.clipped,
            },
            "sources": self.sources,
            "recordings": self.recordings,
            "params": dict(params),
            **(extra or {}),
        }
        (self.tmp / "manifest.json").write_text(
            json.dumps(manifest, indent=2, sort_keys=False, default=json_default) + "\n"
        )
        merge_parts(self._frames, self.tmp / "frames.parquet")
        merge_parts(self._units, self.tmp / "units.parquet")
        shutil.rmtree(self._spill)


def merge_parts(parts: list[Path], out: Path) -> None:
    """Concatenate the parquet files ``parts`` into ``out``, one part in memory at a time.

    The columns are those of every part in order of first appearance (a column a part lacks is
    null there; a column whose type differs between parts takes the types' common supertype),
    and each part becomes one row group of ``out``. Memory is bounded by the largest part, not
    by the number of parts (polars' ``concat(scan_parquet...).sink_parquet`` held more the
    more parts it merged: 81 MB over the imports for 10 six-minute parts, 228 MB for 160).
    The bytes depend only on the parts and their order.

    Raises
    ------
    OutputError
        When the operating system refuses the write (as
        :func:`~gesturedata.util.files.open_output`).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    schemas = [pq.read_schema(p) for p in parts]
    try:
        schema = pa.unify_schemas(schemas, promote_options="permissive")
    except (pa.ArrowInvalid, pa.ArrowTypeError) as err:
        raise DatasetError(
            f"the recordings' frame tables do not fit one table: {err}", path=out.parent
        ) from err
    schema = schema.remove_metadata()
    with open_output(out) as fh:
        writer = pq.ParquetWriter(
            fh, schema, compression="zstd", use_dictionary=_dictionary_columns(schema)
        )
        try:
            for p in parts:
                part = pq.read_table(p)
                n = part.num_rows
                arrays = [
                    part.column(f.name).cast(f.type)
                    if f.name in part.column_names
                    else pa.nulls(n, f.type)
                    for f in schema
                ]
                writer.write_table(pa.Table.from_arrays(arrays, schema=schema))
                del part, arrays
        finally:
            writer.close()


@contextlib.contextmanager
def streaming_dataset(
    target: str | Path, *, unit_length: int, stride: int, force: bool = False
) -> Iterator[DatasetStream]:
    """Open a dataset folder for writing one recording at a time; renamed into place when the
    block ends without error (after :meth:`DatasetStream.finish`), removed otherwise.

    Before anything, a dataset that a writer killed while replacing ``target`` moved away is put
    back, and what dead writers left beside ``target`` is removed
    (:func:`gesturedata.util.files.recover_target`).

    Raises
    ------
    DatasetError
        When ``target`` exists without ``force`` (checked again at the final rename), or exists
        and is not a dataset.
    OutputError
        When the operating system refuses the write (permission denied, no space left on device,
        read-only file system, a file where a folder should be); the partial folder is removed and
        an old dataset at ``target`` kept.
    """
    target = Path(target)
    _folder.check_target(target, force)
    with atomic_dir(target, force=force) as tmp:
        stream = DatasetStream(tmp, unit_length=unit_length, stride=stride)
        yield stream
        if not (tmp / "manifest.json").is_file():
            raise DatasetError("the dataset was not finished", path=target)


def _dictionary_columns(schema: Any) -> list[str]:
    """The columns worth dictionary-encoding: strings (recording, speaker; few distinct values
    per row group). Numbers are not: a dictionary of measured floats only grows the file."""
    import pyarrow as pa

    return [
        f.name for f in schema if pa.types.is_string(f.type) or pa.types.is_large_string(f.type)
    ]
