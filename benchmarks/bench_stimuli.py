"""Stimulus videos: 60 s of one system's Pepper at 30 fps (1,800 frames, 480 x 360) to MP4.

Target (issue 28): under 30 s on the 2-core machine. Timed: reading nothing (the motion is in
memory), forward kinematics of the body, casting every frame and OpenCV's ``mp4v`` encoder;
not timed: writing the trajectory. Same-run baseline: the encoder alone on 1,800 copies of one
rendered frame, so the ratio says what the rendering adds to encoding. Also printed, without a
target: the WebM (VP8) copy the study pages play, a "Robot A" / "Robot B" pair clip and a
640 x 480 clip, each on 10 s and scaled to 60 s.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from benchmarks._timing import timed
from gesturedata.robots import UNIT_JOINTS, get_robot
from gesturedata.stimuli import RenderOptions, render_clip
from gesturedata.stimuli.sources import SystemMotion

SECONDS = 60.0
FPS = 30.0
TARGET_S = 30.0


def _motion(name: str, seconds: float, seed: int) -> SystemMotion:
    """Beat-like motion of every unit joint at 25 Hz, within the limits."""
    rng = np.random.default_rng(seed)
    model = get_robot("pepper")
    lo, hi, _ = model.limits()
    t = np.arange(0.0, seconds + 1.0, 1 / 25)
    phase = rng.uniform(0, 2 * np.pi, 14)
    freq = rng.uniform(0.3, 1.2, 14)
    q = (lo + hi) / 2 + (hi - lo) / 2 * 0.5 * np.sin(2 * np.pi * freq * t[:, None] + phase)
    q, _ = model.clip(q, UNIT_JOINTS)
    return SystemMotion(name, "pepper", t, q, "memory", "")


def _encode_only(path: Path, frame: np.ndarray, n: int) -> None:
    import cv2

    w = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), FPS, frame.shape[1::-1])
    for _ in range(n):
        w.write(frame)
    w.release()


def main() -> bool:
    import cv2

    a, b = _motion("a", SECONDS, 0), _motion("b", SECONDS, 1)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        mp4 = RenderOptions(fps=FPS, web=False)
        run = timed(lambda: render_clip([a], 0.0, SECONDS, root / "one", mp4))
        cap = cv2.VideoCapture(str(root / "one.mp4"))
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        ok, frame = cap.read()
        cap.release()
        base = timed(lambda: _encode_only(root / "enc.mp4", frame, n))
        web = timed(lambda: render_clip([a], 0.0, 10.0, root / "web", RenderOptions(fps=FPS)))
        pair = timed(lambda: render_clip([a, b], 0.0, 10.0, root / "pair", mp4))
        big = RenderOptions(width_px=640, height_px=480, fps=FPS, web=False)
        large = timed(lambda: render_clip([a], 0.0, 10.0, root / "large", big))
    scale = SECONDS / 10.0
    print(
        f"   stimuli {SECONDS:.0f} s at {FPS:.0f} fps ({n} frames, 480x360) to MP4: {run.show()} "
        f"(target < {TARGET_S:.0f} s; {run.wall_s / n * 1e3:.1f} ms a frame); mp4v encoder alone "
        f"on the same frames: {base.show()} (ratio {run.wall_s / base.wall_s:.1f})"
    )
    print(
        f"   with the WebM copy for the pages: {web.wall_s * scale:.1f} s per 60 s (cpu "
        f"{web.cpu_s * scale:.1f} s); a pair clip (two systems, 968x360) to MP4: "
        f"{pair.wall_s * scale:.1f} s per 60 s (cpu {pair.cpu_s * scale:.1f} s); 640x480 to "
        f"MP4: {large.wall_s * scale:.1f} s per 60 s (cpu {large.cpu_s * scale:.1f} s); load "
        f"{large.load:.1f}"
    )
    return bool(ok) and n == round(SECONDS * FPS) and run.wall_s < TARGET_S


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
