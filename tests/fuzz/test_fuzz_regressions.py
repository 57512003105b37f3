"""What the structural fuzzer found (issue 33), written by helpers at test time and checked to
be a clean outcome within a CPU bound (in ``make test``, not only in the fuzz run).

- A BVH hierarchy of thousands of sibling joints (fuzz seed 13, ``bvh`` input 81: 5,000 joints
  under the root of test_freebvh.bvh, 2.6 MB) took 40 s of CPU in ``inspect`` and again in
  ``read``: the rig search compared every pair of siblings in Python, and tried every mirror pair
  against every other (a hand of 240 equal fingers: most of a minute). Now more than 1,024
  joints are refused, the pairs are found at once and the longest 128 kept.
- A questionnaire of one participant row and 10,000 ``{item}_{system}`` columns (seed 13,
  ``questionnaire`` inputs 81 and 86, 99 KB) took 62 s of CPU in ``gesturedata stats``: each
  column was read by its own polars queries on the whole frame, and checked against the header
  as a list. Now the columns are unpivoted at once (0.4 s), and a header of more than 10,000
  columns is refused before polars parses it (60,000 columns aborted the worker in polars under
  its memory cap: seed 20261223, input 45).
- A long-form row with a rating and an empty system cell (seed 20261223, input 74) was a
  TypeError traceback in ``gesturedata stats``; now an error naming the line.
"""

from __future__ import annotations

import time
from pathlib import Path

import fuzz_bvh
import pytest
from click.testing import CliRunner

from gesturedata.cli import _group
from gesturedata.errors import GestureDataWarning, IngestError, StatsError
from gesturedata.ingest import inspect, read
from gesturedata.ingest._bvh_hierarchy import MAX_BVH_JOINTS
from gesturedata.metrics.stats import compare_systems, read_questionnaire
from gesturedata.metrics.stats.questionnaire import MAX_COLUMNS

_ROT = "CHANNELS 3 Zrotation Xrotation Yrotation"


def _with_siblings(n: int, under: str, bone: float = 1.0) -> str:
    """The fuzzer's seed BVH with ``n`` sibling joints (each with an End Site) under the joint
    ``under``, the motion rows widened by three zeros per new joint."""
    head, rows = fuzz_bvh._split(fuzz_bvh.seed_bvh())
    at = next(i for i, ln in enumerate(head) if ln.split()[-1:] == [under]) + 4
    new: list[str] = []
    for k in range(n):
        new += [f"JOINT s{k}", "{", f"OFFSET 0 {bone} 0", _ROT]
        new += ["End Site", "{", f"OFFSET 0 {bone} 0", "}", "}"]
    head[at:at] = new
    return fuzz_bvh._join(head, [r + " 0" * (3 * n) for r in rows])


def _cpu(fn: object, *args: object) -> float:
    t0 = time.process_time()
    fn(*args)  # type: ignore[operator]
    return time.process_time() - t0


@pytest.mark.parametrize("n", [2 * MAX_BVH_JOINTS, 5000])
def test_a_bvh_of_thousands_of_joints_is_refused_quickly(tmp_path: Path, n: int) -> None:
    path = tmp_path / "many.bvh"
    path.write_text(_with_siblings(n, "Hips"))
    t0 = time.process_time()
    for fn in (inspect, read):
        with pytest.raises(IngestError, match=r"line \d+: more than 1024 joints \(MAX_BVH"):
            fn(path)
    assert time.process_time() - t0 < 2.0


def test_a_hand_of_a_thousand_equal_fingers_reads_quickly(tmp_path: Path) -> None:
    """Long equal siblings make a mirror pair each (499,500 of them): the legs search tried each
    against each. Now they read in well under 2 s of CPU, with the arms still found."""
    path = tmp_path / "fingers.bvh"
    path.write_text(_with_siblings(1000, "LeftHand", bone=60.0))
    assert _cpu(read, path) < 2.0
    assert inspect(path).bvh is not None


def _wide(path: Path, n: int) -> Path:
    """A questionnaire of one participant and ``n`` columns ``i<k>_A`` / ``i<k>_B``."""
    cols = ",".join(f"i{k}_{'AB'[k % 2]}" for k in range(n))
    path.write_text(f"participant,{cols}\nP1," + ",".join("3" for _ in range(n)) + "\n")
    return path


def test_a_questionnaire_of_one_huge_line_reads_in_time(tmp_path: Path) -> None:
    table = read_questionnaire(_wide(tmp_path / "wide.csv", 9_999))  # 10,000 columns: allowed
    t0 = time.process_time()
    table = read_questionnaire(_wide(tmp_path / "wide.csv", 9_999))
    assert time.process_time() - t0 < 2.0
    assert table.data.height == 9_999 and table.systems == ("A", "B")
    with (
        pytest.raises(StatsError, match="no participant who rated both"),
        pytest.warns(GestureDataWarning, match="rated only one"),
    ):
        compare_systems(table, "A", "B")


@pytest.mark.parametrize("n", [10_000, 60_000])
def test_a_questionnaire_wider_than_the_limit_is_refused_before_parsing(
    tmp_path: Path, n: int
) -> None:
    """Fuzz seed 20261223, ``questionnaire`` input 45: 60,000 columns (650 KB) aborted the
    process inside polars' CSV reader under a 2 GiB address-space cap (440 MB and 1.5 GB of
    address space without one)."""
    path = _wide(tmp_path / "wide.csv", n)
    t0 = time.process_time()
    with pytest.raises(StatsError, match=r"more than 10,000 columns \(MAX_COLUMNS\)"):
        read_questionnaire(path)
    assert time.process_time() - t0 < 0.5
    assert MAX_COLUMNS == 10_000


def test_an_empty_system_cell_is_an_error_naming_the_line(tmp_path: Path) -> None:
    """Fuzz seed 20261223, ``questionnaire`` input 74: a long-form row with a rating and an empty
    system cell gave a traceback in ``gesturedata stats`` (a system named None)."""
    path = tmp_path / "long.csv"
    path.write_text("participant,system,item,rating\nP1,A,x,3\nP1,B,x,4\nP2,A,x,2\nP2,,x,5\n")
    with pytest.raises(StatsError, match=r"1 ratings have an empty system cell \(.*line 5\)"):
        read_questionnaire(path)
    res = CliRunner().invoke(_group, ["stats", str(path)])
    assert res.exit_code == 1 and "Traceback" not in res.output


def test_wide_ratings_keep_their_order_lines_and_errors(tmp_path: Path) -> None:
    """The unpivoted wide form gives the rows, the missing count and the first bad column's
    error that reading column by column gave."""
    path = tmp_path / "q.csv"
    path.write_text("id,x_A,x_B,y_A,y_B,note\nP1,1,2,NA,4,n\nP2,5, 3 ,2,,n\n")
    t = read_questionnaire(path)
    rows = [
        (r["participant"], r["system"], r["item"], r["line"], r["rating"])
        for r in t.data.to_dicts()
    ]
    assert rows == [
        ("P1", "A", "x", 2, 1.0),
        ("P2", "A", "x", 3, 5.0),
        ("P1", "B", "x", 2, 2.0),
        ("P2", "B", "x", 3, 3.0),
        ("P2", "A", "y", 3, 2.0),
        ("P1", "B", "y", 2, 4.0),
    ]
    assert t.n_missing == 2
    path.write_text("id,x_A,x_B,y_A,y_B\nP1,1,2,oops,4\nP2,5,three,2,1\n")
    with pytest.raises(StatsError, match=r"column 'x_B' has ratings that are not numbers \(line 3"):
        read_questionnaire(path)
