"""Robot animations as joint trajectories: the FGD's independent reference sets (Zabala et al.).

Readers for Choregraphe / QiSDK ``.qianim`` XML, Choregraphe ``.xar`` behaviour timelines and
Choregraphe Python exports (``names``/``times``/``keys`` lists, parsed with :mod:`ast`, never
executed). Key curves are cubic Béziers between keys, sampled exactly with the keys' relative
tangents (:mod:`gesturedata.ingest.animations._curves`); degrees become radians, hand openings stay
0 … 1. A folder of animations becomes a reference set at a common rate.

Public names
------------
read_animation, read_reference_set, animation_files, ANIMATION_SUFFIXES
    By file type; sets at a rate.
read_qianim, read_xar, read_choregraphe_py
    One reader per format.
write_reference_library, REST_POSE_DEG
    The project's own library of designed gestures (:mod:`.library`), the default reference set.

References
----------
Zabala et al. (2022), section 4.1: a GMM fitted on Choregraphe animations as the FGD's feature
extractor.
"""

from __future__ import annotations

from gesturedata.ingest.animations.choregraphe_py import read_choregraphe_py
from gesturedata.ingest.animations.dispatch import (
    ANIMATION_SUFFIXES,
    animation_files,
    read_animation,
    read_reference_set,
)
from gesturedata.ingest.animations.library import REST_POSE_DEG, write_reference_library
from gesturedata.ingest.animations.qianim import read_qianim
from gesturedata.ingest.animations.xar import read_xar

__all__ = [
    "ANIMATION_SUFFIXES",
    "REST_POSE_DEG",
    "animation_files",
    "read_animation",
    "read_choregraphe_py",
    "read_qianim",
    "read_reference_set",
    "read_xar",
    "write_reference_library",
]
