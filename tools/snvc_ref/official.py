"""Reading the official SNVC release without the official repository: save_config.py and epoch_80.tar."""
import builtins
import os
import pickle
import re
import types
from collections import OrderedDict

import numpy as np
import torch

from .config import Config, ConfigError, preset


class ConvertError(ValueError):
    pass


# ------------------------------------------------------------------------------------------------ save_config.py
class EasyDict(dict):
    """Stand-in for easydict.EasyDict: attribute access on a dict, nested dicts converted."""

    def __init__(self, d=None, **kw):
        super().__init__()
        d = dict(d or {}, **kw)
        for k, v in d.items():
            self[k] = v

    def __setitem__(self, k, v):
        super().__setitem__(k, self._conv(v))

    @classmethod
    def _conv(cls, v):
        if isinstance(v, dict) and not isinstance(v, EasyDict):
            return EasyDict(v)
        if isinstance(v, (list, tuple)):
            return type(v)(cls._conv(x) for x in v)
        return v

    def __getattr__(self, k):
        try:
            return self[k]
        except KeyError:
            raise AttributeError(k) from None

    def __setattr__(self, k, v):
        self[k] = v

    def __delattr__(self, k):
        del self[k]


class _Stub(types.ModuleType):
    """A module/object that absorbs any use: attributes and calls give more stubs."""

    def __init__(self, name="stub"):
        super().__init__(name)

    def __getattr__(self, k):
        if k.startswith("__") and k.endswith("__"):
            raise AttributeError(k)
        return _Stub(f"{self.__name__}.{k}")

    def __call__(self, *a, **kw):
        return _Stub(f"{self.__name__}()")

    def __iter__(self):
        return iter(())


_REAL_MODULES = {"os", "os.path", "sys", "math", "numpy", "copy", "json", "time", "datetime", "collections",
                 "pathlib", "re", "functools", "itertools"}


def read_save_config(path):
    """Execute an official save_config.py with stub modules; returns its cfg (EasyDict-like)."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            src = f.read()
    except OSError as e:
        raise ConvertError(f"cannot read config {path}: {e.strerror}") from None
    easydict = types.ModuleType("easydict")
    easydict.EasyDict = EasyDict
    easydict.edict = EasyDict
    real_import = builtins.__import__

    def guarded_import(name, globals=None, locals=None, fromlist=(), level=0):
        if level == 0 and name in ("easydict",):
            return easydict
        if level == 0 and (name in _REAL_MODULES or name.split(".")[0] in ("numpy",)):
            return real_import(name, globals, locals, fromlist, level)
        return _Stub(name)

    bi = dict(vars(builtins))
    bi["__import__"] = guarded_import
    ns = {"__builtins__": bi, "__name__": "save_config", "__file__": os.path.abspath(path)}
    try:
        exec(compile(src, path, "exec"), ns)
    except Exception as e:  # noqa: BLE001 - report any failure of the foreign file clearly
        raise ConvertError(f"{path}: executing the config failed: {type(e).__name__}: {e}") from None
    for name in ("cfg", "config", "__C", "C"):
        v = ns.get(name)
        if isinstance(v, dict):
            return v if isinstance(v, EasyDict) else EasyDict(v)
    raise ConvertError(f"{path}: defines no 'cfg' dictionary")


def _get(cfg, key, default=None):
    if isinstance(cfg, dict):
        return cfg.get(key, default)
    return getattr(cfg, key, default)


def _get_ci(d, key):
    """Case-insensitive lookup (HRNet 'extra' configs use NUM_MODULES or num_modules)."""
    if not isinstance(d, dict):
        return None
    for k, v in d.items():
        if str(k).lower() == key.lower():
            return v
    return None


def _num_list(cfg, key, n, where):
    v = _get(cfg, key)
    if v is None:
        raise ConvertError(f"{where}: cfg.{key} is missing")
    try:
        v = [float(x) for x in np.asarray(v, dtype=np.float64).ravel().tolist()]
    except (TypeError, ValueError):
        raise ConvertError(f"{where}: cfg.{key} = {v!r} is not a list of numbers") from None
    if len(v) != n:
        raise ConvertError(f"{where}: cfg.{key} = {v} must have {n} numbers")
    return v


def hrnet_layout_from_config(cfg, where):
    """(width, modules[3], blocks) as far as the config states them; None for what it does not say."""
    width = modules = blocks = None
    bname = _get(cfg, "backbone")
    sub = _get(cfg, bname) if isinstance(bname, str) else None
    if sub is None:
        sub = _get(cfg, "hrnet") or _get(cfg, "hrfeat")
    name = _get(sub, "name") if sub is not None else None
    if name is None and isinstance(bname, str):
        name = bname
    if isinstance(name, str):
        m = re.search(r"w(\d+)", name.lower())
        if m:
            width = int(m.group(1))
    extra = _get(sub, "extra") if sub is not None else None
    if extra is None and sub is not None:
        extra = _get_ci(sub, "extra")
    if isinstance(extra, dict):
        mods, blks = [], []
        for s in (2, 3, 4):
            st = _get_ci(extra, f"stage{s}")
            if not isinstance(st, dict):
                mods = blks = None
                break
            mods.append(int(_get_ci(st, "num_modules")))
            nb = _get_ci(st, "num_blocks")
            blks.extend(int(b) for b in nb)
            ch = _get_ci(st, "num_channels")
            if ch is not None:
                ch = [int(c) for c in ch]
                w = ch[0]
                if ch != [w * 2 ** i for i in range(len(ch))]:
                    raise ConvertError(f"{where}: HRNet stage{s} channels {ch} are not w, 2w, 4w, ...")
                if width is not None and w != width:
                    raise ConvertError(f"{where}: HRNet name says width {width}, stage{s} channels say {w}")
                width = w
            blk = _get_ci(st, "block")
            if blk is not None and str(blk).upper() != "BASIC":
                raise ConvertError(f"{where}: HRNet stage{s} block {blk!r} unsupported (BASIC expected)")
        if mods:
            modules = mods
        if blks:
            if len(set(blks)) != 1:
                raise ConvertError(f"{where}: HRNet blocks per branch {blks} must all be equal")
            blocks = blks[0]
    return width, modules, blocks


# ------------------------------------------------------------------------------------------------ checkpoint
class _Permissive(pickle.Unpickler):
    """Unpickler that resolves torch/numpy/collections classes and turns anything else into a stub object."""

    SAFE_PREFIXES = ("torch", "collections", "numpy", "_codecs", "builtins", "copyreg")

    def find_class(self, module, name):
        if module.split(".")[0] in self.SAFE_PREFIXES:
            try:
                return super().find_class(module, name)
            except (ImportError, AttributeError):
                pass
        return type(name, (_Placeholder,), {"__module__": "snvc_stub." + module})


class _Placeholder(dict):
    def __init__(self, *a, **kw):
        pass

    def __setstate__(self, state):
        if isinstance(state, dict):
            self.update(state)

    def __reduce__(self):
        return (dict, (dict(self),))


_permissive_module = types.ModuleType("snvc_permissive_pickle")
_permissive_module.__dict__.update({k: v for k, v in vars(pickle).items() if not k.startswith("__")})
_permissive_module.Unpickler = _Permissive
_permissive_module.load = lambda f, **kw: _Permissive(f, **kw).load()


def _load_permissive(path):
    # Some torch builds (Debian's 1.13) ignore pickle_module when weights_only is False and use the module-level
    # `pickle` of torch.serialization: swap that too while loading.
    import torch.serialization as ts
    saved = ts.pickle
    ts.pickle = _permissive_module
    try:
        return _torch_load(path, pickle_module=_permissive_module, weights_only=False)
    finally:
        ts.pickle = saved


def _torch_load(path, **kw):
    try:
        return torch.load(path, map_location="cpu", **kw)
    except TypeError as e:
        if "weights_only" in str(e) and "weights_only" in kw:
            kw = dict(kw)
            kw.pop("weights_only")
            return torch.load(path, map_location="cpu", **kw)
        raise


def load_checkpoint_state_dict(path):
    """official checkpoint -> OrderedDict name -> tensor. Tries the restricted (weights-only) loader first, then a
    permissive unpickler that stubs unknown classes (e.g. an EasyDict stored next to the state_dict)."""
    if not os.path.isfile(path):
        raise ConvertError(f"checkpoint {path} does not exist")
    errors = []
    obj = None
    for loader in (lambda: _torch_load(path, weights_only=True), lambda: _load_permissive(path)):
        try:
            obj = loader()
            break
        except Exception as e:  # noqa: BLE001
            errors.append(f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}")
    if obj is None:
        raise ConvertError(f"{path}: not a readable PyTorch checkpoint ({'; '.join(errors)})")
    if isinstance(obj, dict) and "state_dict" in obj:
        sd = obj["state_dict"]
    elif isinstance(obj, dict) and obj and all(torch.is_tensor(v) for v in obj.values()):
        sd = obj
    else:
        keys = list(obj)[:10] if isinstance(obj, dict) else type(obj).__name__
        raise ConvertError(f"{path}: no 'state_dict' in the checkpoint (found {keys})")
    if not isinstance(sd, dict) or not all(torch.is_tensor(v) for v in sd.values()):
        raise ConvertError(f"{path}: 'state_dict' is not a mapping of names to tensors")
    sd = OrderedDict(sd)
    if sd and all(k.startswith("module.") for k in sd):
        sd = OrderedDict((k[len("module."):], v) for k, v in sd.items())
    return sd


def detect_norm(sd):
    """docs/spec/va_model.md §7: BN variant iff conv1.0.1.running_mean exists."""
    if "conv1.0.1.running_mean" in sd:
        return "bn"
    if "conv1.0.1.weight" in sd:
        return "gn"
    raise ConvertError("checkpoint has no conv1.0.1.* (not an SNVC V-A state_dict?)")


def config_from_official(cfg_off, sd, where):
    """Our Config from an official save_config cfg plus the checkpoint (which decides what the config leaves open
    and must agree with what it states)."""
    vt = _get(cfg_off, "vernier_type")
    if vt is not None and vt != "BEV_type3":
        raise ConvertError(f"{where}: vernier_type {vt!r} is not supported (only 'BEV_type3', the V-A model)")
    for flag, prefix in (("use_part_reg_head", "part_reg_head."), ("use_bbox_head", "bbox_head.")):
        if _get(cfg_off, flag) or any(k.startswith(prefix) for k in sd):
            raise ConvertError(f"the checkpoint/config enables the optional head '{prefix[:-1]}' ({flag}); "
                               "snvc implements V-A without it and cannot convert this model")
    if _get(cfg_off, "add_xy"):
        raise ConvertError(f"{where}: add_xy is set; this variant is not supported")
    grid = _num_list(cfg_off, "grid_resolution", 3, where)
    if any(g != int(g) for g in grid):
        raise ConvertError(f"{where}: cfg.grid_resolution {grid} must be integers")
    grid = [int(g) for g in grid]
    for ax, key in enumerate(("n_sample_h", "n_sample_w", "n_sample_l")):
        v = _get(cfg_off, key)
        if v is not None and int(v) != grid[ax]:
            raise ConvertError(f"{where}: cfg.{key} = {v} differs from grid_resolution {grid}")
    res = _num_list(cfg_off, "resolution", 2, where)
    if res[0] != res[1]:
        raise ConvertError(f"{where}: cfg.resolution {res} is not square; snvc supports square crops only "
                           "(spec §2.5 normalises x by resolution[1] and y by resolution[0])")
    ranges = {k: _num_list(cfg_off, k, 2, where) for k in ("x_range", "y_range", "z_range")}
    grid_range = _num_list(cfg_off, "grid_range", 3, where)
    mean = _get(cfg_off, "img_mean")
    std = _get(cfg_off, "img_std")
    warnings = []
    if mean is None or std is None:
        warnings.append("cfg.img_mean/img_std missing: using the ImageNet values")
    mean = _num_list(cfg_off, "img_mean", 3, where) if mean is not None else [0.485, 0.456, 0.406]
    std = _num_list(cfg_off, "img_std", 3, where) if std is not None else [0.229, 0.224, 0.225]

    norm = detect_norm(sd)
    gn = _get(cfg_off, "gn")
    if gn is not None and bool(gn) != (norm == "gn"):
        raise ConvertError(f"{where}: cfg.gn = {gn} but the checkpoint has {'Group' if norm == 'gn' else 'Batch'}"
                           "Norm layers (conv1.0.1.running_mean decides, spec §7): config and checkpoint differ")

    def shape(k):
        if k not in sd:
            raise ConvertError(f"checkpoint lacks {k}")
        return tuple(sd[k].shape)

    ck_width = shape("feat_net.transition1.0.0.weight")[0]
    ck_modules = []
    for s in (2, 3, 4):
        idx = {int(m.group(1)) for k in sd for m in [re.match(rf"feat_net\.stage{s}\.(\d+)\.", k)] if m}
        ck_modules.append(max(idx) + 1 if idx else 0)
    idx = {int(m.group(1)) for k in sd for m in [re.match(r"feat_net\.stage2\.0\.branches\.0\.(\d+)\.", k)] if m}
    ck_blocks = max(idx) + 1 if idx else 0
    width, modules, blocks = hrnet_layout_from_config(cfg_off, where)
    for what, c, k in (("HRNet width", width, ck_width), ("HRNet modules", modules, ck_modules),
                       ("HRNet blocks", blocks, ck_blocks)):
        if c is not None and c != k:
            raise ConvertError(f"{where}: {what} {c} in the config, {k} in the checkpoint")
    dim = shape("conv1.0.0.weight")[0]
    out_ch = _get(_get(cfg_off, "hrfeat") or {}, "output_channel")
    num_parts = int(_get(cfg_off, "num_parts", shape("hm2.weight")[0]))
    if num_parts != shape("hm2.weight")[0]:
        raise ConvertError(f"{where}: num_parts {num_parts} but hm2.weight has {shape('hm2.weight')[0]} outputs")
    c = Config(preset="custom", crop=int(res[0]), grid=grid, x_range=ranges["x_range"], y_range=ranges["y_range"],
               z_range=ranges["z_range"], grid_range=grid_range, dim=dim, hrnet_width=ck_width,
               hrnet_modules=ck_modules, hrnet_blocks=ck_blocks, norm=norm, gn_groups=32, num_parts=num_parts,
               img_mean=mean, img_std=std)
    if out_ch is not None and int(out_ch) != ck_width:
        warnings.append(f"cfg.hrfeat.output_channel = {out_ch} differs from the HRNet width {ck_width}")
    try:
        c.validate()
    except ConfigError as e:
        raise ConvertError(f"{where}: the model's config cannot run on snvc: {e}") from None
    p = preset("paper")
    if c.replace(preset="paper").to_dict() == p.to_dict():
        c.preset = "paper"
    return c, warnings


def check_against_reference(cfg, sd):
    """Strict name/shape check of an official state_dict against our reference at cfg; returns our tensors."""
    from .model import VernierScale
    with torch.no_grad():
        ref = VernierScale(cfg).state_dict()
    missing = [k for k in ref if k not in sd and not k.endswith("num_batches_tracked")]
    unexpected = [k for k in sd if k not in ref]
    problems = []
    if missing:
        problems.append(f"{len(missing)} missing tensor(s), first: {', '.join(missing[:5])}")
    if unexpected:
        problems.append(f"{len(unexpected)} unexpected tensor(s), first: {', '.join(unexpected[:5])}")
    for k, v in ref.items():
        if k in sd and tuple(sd[k].shape) != tuple(v.shape):
            problems.append(f"tensor {k} has shape {list(sd[k].shape)}, the config needs {list(v.shape)}")
            break
    if problems:
        raise ConvertError("checkpoint does not match the reference model at the derived config: " +
                           "; ".join(problems))
    out = OrderedDict()
    for k in ref:
        if k.endswith("num_batches_tracked"):
            continue
        t = sd[k]
        if not t.is_floating_point():
            raise ConvertError(f"tensor {k} has dtype {t.dtype}, expected floating point")
        a = t.detach().to(torch.float32).contiguous().numpy()
        if not np.isfinite(a).all():
            raise ConvertError(f"tensor {k} has NaN or Inf values")
        out[k] = a
    return out
