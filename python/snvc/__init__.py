"""snvc: the Stereo Neural Vernier Caliper (AAAI 2022) as Vulkan compute shaders, from Python.

    import cv2, snvc
    left = cv2.imread("image_2/000000.png")[:, :, ::-1]      # H x W x 3 uint8, RGB (channels="bgr" for cv2's order)
    right = cv2.imread("image_3/000000.png")[:, :, ::-1]
    calib = snvc.read_calib("calib/000000.txt")               # or {"P2": 3x4, "P3": 3x4}
    refiner = snvc.Refiner(snvc.shipped_weights("va"))
    for box in refiner.refine(left, right, calib, snvc.read_labels("proposals/000000.txt")):
        print(box["status"], box["location"], box["rotation_y"])

Boxes are dicts of KITTI's label fields: "type" (str), "truncated", "occluded" (int), "alpha", "bbox" (left, top,
right, bottom pixels), "dimensions" (h, w, l metres), "location" (x, y, z metres: the bottom centre, camera frame
x right, y down, z forward), "rotation_y" (radians), "score" (optional). Refiner.refine adds "status" ("refined",
"filtered", "not seen"), "why", "part_confidence" and "rotation". Errors raise snvc.Error (a RuntimeError) naming
the cause. Network runs release the GIL; one object serves one call at a time (other calls wait), separate
objects run concurrently.
"""
import json as _json
import os as _os

from ._snvc import Detector, Error, Refiner, format_label, read_calib, read_labels  # noqa: F401

__all__ = ["Detector", "Error", "Refiner", "evaluate", "format_label", "read_calib", "read_labels",
           "shipped_weights"]

_SHIPPED = {"m": "snvc-m-tiny-synthetic.safetensors", "va": "snvc-va-tiny-synthetic.safetensors",
            "vs": "snvc-vs-tiny-synthetic.safetensors", "policy": "cascade-policy-va-tiny.json",
            "policy-align": "cascade-policy-align-tiny.json"}


def shipped_weights(kind):
    """Path of a shipped file: kind "m", "va", "vs", "policy" (M + V-A) or "policy-align" (M + stereo alignment,
    with refine_align=True). Looked up in $SNVC_WEIGHTS_DIR, then next to the
    package (an installed wheel), then in the source tree the module was built from."""
    if kind not in _SHIPPED:
        raise ValueError("kind must be one of %s, got %r" % (", ".join(sorted(_SHIPPED)), kind))
    here = _os.path.dirname(_os.path.abspath(__file__))
    dirs = [_os.environ.get("SNVC_WEIGHTS_DIR", ""), _os.path.join(here, "weights")]
    try:
        from ._source_dir import SOURCE_DIR
        dirs.append(_os.path.join(SOURCE_DIR, "weights"))
    except ImportError:
        pass
    for d in dirs:
        p = _os.path.join(d, _SHIPPED[kind])
        if d and _os.path.isfile(p):
            return p
    raise Error("shipped file %s not found in %s (set SNVC_WEIGHTS_DIR)" % (_SHIPPED[kind], ", ".join(d for d in dirs if d)))


def evaluate(gt_dir, det_dir, split="", classes=("Car", "Pedestrian", "Cyclist")):
    """KITTI's metrics (snvc eval) for label folders: the document of `snvc eval --json` as a dict."""
    return _json.loads(_snvc_eval(gt_dir, det_dir, split, list(classes)))


from ._snvc import _evaluate_json as _snvc_eval  # noqa: E402
