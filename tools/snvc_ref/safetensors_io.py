"""Minimal safetensors reader/writer (no external package) and the snvc weight-file format.

File layout: 8-byte little-endian header length n, n bytes of JSON header
``{name: {"dtype": "F32", "shape": [...], "data_offsets": [begin, end]}, "__metadata__": {str: str}}``,
then the raw little-endian tensor bytes; offsets are relative to the first byte after the header.

snvc weight files (``export_weights``): official tensor names and raw shapes (docs/spec/va_model.md §7); BatchNorm
layers as ``weight``, ``bias``, ``running_mean``, ``running_var`` (``num_batches_tracked`` dropped, the C++ loader
folds BN); all float32; the config as JSON under ``__metadata__["snvc_config"]``.
"""
import hashlib
import json
import os
import struct
import tempfile
from collections import OrderedDict

import numpy as np

from .config import Config

MAX_HEADER = 100 * 1024 * 1024
DTYPES = {"F64": np.float64, "F32": np.float32, "F16": np.float16, "I64": np.int64, "I32": np.int32,
          "I16": np.int16, "I8": np.int8, "U8": np.uint8, "BOOL": np.bool_}
NP_TO_DT = {np.dtype(v).newbyteorder("<"): k for k, v in DTYPES.items()}
CONFIG_KEY = "snvc_config"


class SafetensorsError(ValueError):
    pass


def file_sha256(path):
    """SHA-256 of a file's bytes (hex), read in 1 MiB chunks: the identity of a weight file in manifests."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _to_numpy(t):
    if hasattr(t, "detach"):  # torch tensor
        t = t.detach().cpu().contiguous().numpy()
    a = np.asarray(t)
    return np.asarray(a.astype(a.dtype.newbyteorder("<"), copy=False), order="C")


def atomic_write_bytes(path, chunks):
    """Write to a temp file in the target directory, fsync, then rename: never a half-written output."""
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".part", dir=d)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as f:
            for c in chunks:
                f.write(c)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def save(path, tensors, metadata=None):
    """tensors: ordered mapping name -> array/tensor (kept in order); metadata: str -> str."""
    header = OrderedDict()
    arrays = []
    off = 0
    for name, t in tensors.items():
        if not isinstance(name, str) or name == "__metadata__":
            raise SafetensorsError(f"bad tensor name {name!r}")
        a = _to_numpy(t)
        if a.dtype not in NP_TO_DT:
            raise SafetensorsError(f"{name}: unsupported dtype {a.dtype}")
        n = a.nbytes
        header[name] = {"dtype": NP_TO_DT[a.dtype], "shape": list(a.shape), "data_offsets": [off, off + n]}
        arrays.append(a)
        off += n
    if metadata:
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in metadata.items()):
            raise SafetensorsError("__metadata__ must map str to str")
        header["__metadata__"] = dict(metadata)
    h = json.dumps(header, separators=(",", ":")).encode("utf-8")
    h += b" " * ((8 - len(h) % 8) % 8)  # pad to 8-byte alignment, as the reference library does
    atomic_write_bytes(path, [struct.pack("<Q", len(h)), h] + [a.tobytes() for a in arrays])


def load(path, check_finite=False):
    """Returns (OrderedDict name -> numpy array, metadata dict). Validates the whole header first."""
    with open(path, "rb") as f:
        data = f.read()
    return loads(data, where=str(path), check_finite=check_finite)


def loads(data, where="<bytes>", check_finite=False):
    def fail(msg):
        raise SafetensorsError(f"{where}: {msg}")

    if len(data) < 8:
        fail(f"truncated: {len(data)} bytes, no header length")
    (n,) = struct.unpack("<Q", data[:8])
    if n > MAX_HEADER:
        fail(f"header length {n} exceeds the {MAX_HEADER}-byte limit")
    if 8 + n > len(data):
        fail(f"truncated: header length {n} but only {len(data) - 8} bytes follow")
    def pairs(items):
        d = OrderedDict()
        for k, v in items:
            if k in d:
                raise SafetensorsError(f"{where}: duplicate key {k!r} in the header")
            d[k] = v
        return d

    try:
        header = json.loads(data[8:8 + n].decode("utf-8"), object_pairs_hook=pairs)
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        fail(f"header is not valid JSON: {e}")
    if not isinstance(header, dict):
        fail("header is not a JSON object")
    meta = header.pop("__metadata__", None) or {}
    if not isinstance(meta, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in meta.items()):
        fail("__metadata__ must be an object of string values")
    body = len(data) - 8 - n
    spans = []
    for name, e in header.items():
        if not isinstance(e, dict) or set(e) != {"dtype", "shape", "data_offsets"}:
            fail(f"tensor {name!r}: entry must have exactly dtype, shape, data_offsets")
        if e["dtype"] not in DTYPES:
            fail(f"tensor {name!r}: unsupported dtype {e['dtype']!r}")
        shape, offs = e["shape"], e["data_offsets"]
        if not isinstance(shape, list) or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                                  for s in shape):
            fail(f"tensor {name!r}: bad shape {shape!r}")
        if (not isinstance(offs, list) or len(offs) != 2 or
                not all(isinstance(o, int) and not isinstance(o, bool) for o in offs)):
            fail(f"tensor {name!r}: bad data_offsets {offs!r}")
        b, en = offs
        if not 0 <= b <= en <= body:
            fail(f"tensor {name!r}: data_offsets {offs} out of range (data section is {body} bytes)")
        need = int(np.prod(shape, dtype=np.int64)) * np.dtype(DTYPES[e["dtype"]]).itemsize
        if en - b != need:
            fail(f"tensor {name!r}: {en - b} bytes for shape {shape} {e['dtype']} (needs {need})")
        spans.append((b, en, name))
    spans.sort()
    pos = 0
    for b, en, name in spans:
        if b < pos:
            fail(f"tensor {name!r}: data_offsets overlap the previous tensor")
        if b > pos:
            fail(f"tensor {name!r}: gap in the data section before byte {b}")
        pos = en
    if pos != body:
        fail(f"data section has {body - pos} trailing bytes not covered by any tensor")
    out = OrderedDict()
    base = 8 + n
    for name, e in header.items():
        b, en = e["data_offsets"]
        a = np.frombuffer(data, dtype=np.dtype(DTYPES[e["dtype"]]).newbyteorder("<"), count=(en - b) //
                          np.dtype(DTYPES[e["dtype"]]).itemsize, offset=base + b).reshape(e["shape"]).copy()
        if check_finite and a.dtype.kind == "f" and not np.isfinite(a).all():
            fail(f"tensor {name!r} has NaN or Inf values")
        out[name] = a
    return out, meta


# ------------------------------------------------------------------------------------------------ snvc weights
def weight_tensors(state_dict):
    """Official state_dict -> our stored tensors: drop num_batches_tracked, float32, same order."""
    out = OrderedDict()
    for k, v in state_dict.items():
        if k.endswith("num_batches_tracked"):
            continue
        out[k] = _to_numpy(v).astype(np.float32)
    return out


def export_weights(model, path, extra_metadata=None):
    """Write a reference VernierScale's weights as an snvc weight file."""
    cfg = model.cfg
    meta = {CONFIG_KEY: cfg.to_json(), "snvc_format": "weights"}
    if extra_metadata:
        meta.update(extra_metadata)
    save(path, weight_tensors(model.state_dict()), meta)


def expected_weight_shapes(cfg: Config):
    """Ordered name -> shape of every tensor an snvc weight file must hold for cfg."""
    from .model import VernierScale
    import torch
    with torch.no_grad():
        sd = VernierScale(cfg).state_dict()
    return OrderedDict((k, tuple(v.shape)) for k, v in sd.items() if not k.endswith("num_batches_tracked"))


def read_config(meta, where="file"):
    if CONFIG_KEY not in meta:
        raise SafetensorsError(f"{where}: __metadata__ has no '{CONFIG_KEY}'")
    return Config.from_json(meta[CONFIG_KEY], where)


def load_weights(path):
    """snvc weight file -> (Config, VernierScale in eval mode). Checks names and shapes strictly."""
    import torch
    from .model import VernierScale
    tensors, meta = load(path, check_finite=True)
    cfg = read_config(meta, str(path))
    model = VernierScale(cfg)
    sd = model.state_dict()
    exp = [k for k in sd if not k.endswith("num_batches_tracked")]
    for k in exp:
        if k not in tensors:
            raise SafetensorsError(f"{path}: missing tensor {k}")
        if tuple(tensors[k].shape) != tuple(sd[k].shape):
            raise SafetensorsError(f"{path}: tensor {k} has shape {list(tensors[k].shape)}, "
                                   f"expected {list(sd[k].shape)}")
        if tensors[k].dtype != np.float32:
            raise SafetensorsError(f"{path}: tensor {k} has dtype {tensors[k].dtype}, expected float32")
    extra = [k for k in tensors if k not in sd or k.endswith("num_batches_tracked")]
    if extra:
        raise SafetensorsError(f"{path}: unexpected tensor {extra[0]}")
    new = OrderedDict()
    for k, v in sd.items():
        new[k] = v.clone() if k.endswith("num_batches_tracked") else torch.from_numpy(tensors[k])
    model.load_state_dict(new, strict=True)
    return cfg, model.eval()
