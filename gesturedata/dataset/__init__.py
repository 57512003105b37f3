"""Datasets of units of movement: cutting, the dataset folder, conversion and exports.

The stage after retargeting: a joint trajectory is cut into units of movement (L consecutive poses
of J joints, never across a gap), several recordings go into one dataset folder
(``manifest.json`` + ``frames.parquet`` + ``units.parquet``, written atomically), and a dataset
can be exported for training code (NumPy ``.npz``), spreadsheets (CSV) and the LeRobot v3 layout.
``convert`` takes a :class:`ConvertOptions` (what the dataset holds) and a :class:`RunOptions`
(how the run goes), both in :mod:`.convert_options`. Names other than :func:`convert` are loaded
lazily. :func:`convert` is bound here eagerly: its
module has the same name, and importing a submodule would otherwise shadow the function.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gesturedata.util.lazy import lazy_attributes

if TYPE_CHECKING:  # what the lazy names are, for type checkers (py.typed): never run
    from gesturedata.dataset._parquet import keypoints_on_frames
    from gesturedata.dataset.conversion import ConvertSummary, convert
    from gesturedata.dataset.convert_options import ConvertOptions, RunOptions
    from gesturedata.dataset.export import export_csv, export_npz
    from gesturedata.dataset.folder import DATASET_FORMAT, DatasetRecording, write_dataset
    from gesturedata.dataset.lerobot import export_lerobot
    from gesturedata.dataset.reader import Dataset, read_dataset
    from gesturedata.dataset.units import cut_units, play_units

__all__ = [
    "DATASET_FORMAT",
    "ConvertOptions",
    "ConvertSummary",
    "Dataset",
    "DatasetRecording",
    "RunOptions",
    "convert",
    "cut_units",
    "export_csv",
    "export_lerobot",
    "export_npz",
    "keypoints_on_frames",
    "play_units",
    "read_dataset",
    "write_dataset",
]

_WHERE = {
    "cut_units": "units",
    "play_units": "units",
    "DATASET_FORMAT": "folder",
    "keypoints_on_frames": "_parquet",
    "Dataset": "reader",
    "DatasetRecording": "folder",
    "read_dataset": "reader",
    "write_dataset": "folder",
    "ConvertSummary": "conversion",
    "ConvertOptions": "convert_options",
    "RunOptions": "convert_options",
    "convert": "conversion",
    "export_csv": "export",
    "export_npz": "export",
    "export_lerobot": "lerobot",
}


__getattr__, __dir__ = lazy_attributes(__name__, _WHERE, __all__)
