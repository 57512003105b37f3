"""Reader of the motion timelines in Choregraphe behaviour files (``.xar``, ``xar_version="3"``).

A behaviour is a tree of boxes; a timeline box holds the key curves::

    <ChoregrapheProject xmlns="http://www.aldebaran-robotics.com/schema/choregraphe/project.xsd"
                        xar_version="3">
      <Box name="root" ...>
        <Timeline enable="1" fps="25" start_frame="1" end_frame="-1" size="60">
          <ActuatorList model="">
            <ActuatorCurve name="value" actuator="HeadPitch" mute="0" unit="0">
              <Key frame="15" value="-10.5">
                <Tangent side="left" interpType="bezier" abscissaParam="-4.7" ordinateParam="0"/>
                ...

The curves are those of ``.qianim`` files (same keys and relative tangents) with numbered units
(``0`` degree, ``1`` hand opening; a missing unit means degrees except for the hands, NAOqi's
rule) and ``mute="1"`` for muted curves; the rate is the timeline's ``fps``. The first timeline
that holds curves is read (``timeline=`` picks another; the count is in the provenance).
"""

from __future__ import annotations

from pathlib import Path

from gesturedata.errors import IngestError
from gesturedata.ingest._reader_boundary import reader_boundary
from gesturedata.ingest.animations._curves import trajectory_from_curves
from gesturedata.ingest.animations.qianim import attr, curves_of, local, parse_xml
from gesturedata.types import JointTrajectory

__all__ = ["read_xar"]


@reader_boundary
def read_xar(path: str | Path, *, robot: str = "pepper", timeline: int = 0) -> JointTrajectory:
    """Read the key curves of a behaviour's timeline, sampled once per frame.

    Parameters
    ----------
    path
        The ``.xar`` file (e.g. ``behavior.xar`` of a Choregraphe project).
    robot
        Robot name given to the trajectory.
    timeline
        Which of the timelines holding curves to read (0: the first, in document order), for
        behaviours with several.

    Returns
    -------
    JointTrajectory
        (T, J) radians (hands 0 … 1), times from the first key.
    """
    path = Path(path)
    root = parse_xml(path)
    if local(root.tag) != "ChoregrapheProject":
        raise IngestError(
            f"{path}: root element is <{local(root.tag)}>, not <ChoregrapheProject>; is it a "
            "Choregraphe .xar file?",
            path=path,
        )
    timelines = [
        t
        for t in root.iter()
        if local(t.tag) == "Timeline" and any(local(e.tag) == "ActuatorCurve" for e in t.iter())
    ]
    if not timelines:
        raise IngestError(f"{path}: no Timeline with ActuatorCurve elements", path=path)
    # a timeline nested in another is counted by its innermost holder only
    innermost = [
        t
        for t in timelines
        if not any(o is not t and any(i is o for i in t.iter()) for o in timelines)
    ]
    if timeline >= len(innermost):
        raise IngestError(
            f"{path}: asked for timeline {timeline} but it has {len(innermost)} with curves",
            path=path,
            field="timeline",
            value=timeline,
        )
    chosen = innermost[timeline]
    fps_text = attr(chosen, "fps")
    try:
        fps = float(fps_text) if fps_text is not None else float("nan")
    except ValueError:
        fps = float("nan")
    if not fps > 0:
        raise IngestError(
            f"{path}: Timeline #{timeline + 1} has fps={fps_text!r}; expected a positive number",
            path=path,
            field="fps",
            value=fps_text,
        )
    curves, muted = curves_of(chosen, path)
    if not curves:
        raise IngestError(f"{path}: Timeline #{timeline + 1} has no unmuted curve", path=path)
    return trajectory_from_curves(
        curves,
        step=1.0,
        rate_hz=fps,
        path=str(path),
        fmt="xar",
        robot=robot,
        muted=muted,
        timeline=timeline,
        timelines=len(innermost),
    )
