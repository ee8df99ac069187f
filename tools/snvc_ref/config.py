"""Hyper-parameters of the SNVC V-A network (docs/spec/va_model.md §1, §3, §6.2).

The JSON schema is the one of the C++ header include/snvc/model/config.hpp; a weight file stores it as a JSON
string under safetensors ``__metadata__["snvc_config"]``. Every key is required in a file; presets fill them in code.
"""
import copy
import json
import math
from dataclasses import dataclass, field, asdict
from typing import List

from .config_json import JsonConfig

MODEL_NAME = "snvc-va"
VS_MODEL_NAME = "snvc-vs"   # V-S: the same keys; its input voxel is M's GV (2*hrnet_width = GV channels)
MODEL_NAMES = (MODEL_NAME, VS_MODEL_NAME)

KEYS = ("model", "preset", "crop", "grid", "x_range", "y_range", "z_range", "grid_range", "dim", "hrnet_width",
        "hrnet_modules", "hrnet_blocks", "norm", "gn_groups", "num_parts", "img_mean", "img_std")


class ConfigError(ValueError):
    """A config the architecture cannot run, or a malformed config file; the message says why."""


@dataclass
class Config(JsonConfig):
    KEYS = KEYS
    ERROR = ConfigError
    LABEL = "snvc config"

    model: str = MODEL_NAME
    preset: str = "paper"
    crop: int = 512
    grid: List[int] = field(default_factory=lambda: [32, 128, 192])          # N_h, N_w, N_l
    x_range: List[float] = field(default_factory=lambda: [-1.905, 1.905])
    y_range: List[float] = field(default_factory=lambda: [-1.55, 1.55])
    z_range: List[float] = field(default_factory=lambda: [-2.865, 2.865])
    grid_range: List[float] = field(default_factory=lambda: [3.1, 3.81, 5.73])  # H_r, W_r, L_r
    dim: int = 32
    hrnet_width: int = 32
    hrnet_modules: List[int] = field(default_factory=lambda: [1, 4, 3])
    hrnet_blocks: int = 4
    norm: str = "bn"
    gn_groups: int = 32
    num_parts: int = 9
    img_mean: List[float] = field(default_factory=lambda: [0.485, 0.456, 0.406])
    img_std: List[float] = field(default_factory=lambda: [0.229, 0.224, 0.225])

    # ---- derived sizes (same names as the C++ Config) ----
    def feat_size(self) -> int:
        return self.crop // 4

    def voxel_channels(self) -> int:
        return 2 * self.hrnet_width

    def bev_channels(self) -> int:
        return self.dim * self.grid[0] // 4

    def coord_blocks(self) -> int:
        """Stride-2 BasicBlocks after block 0 of the coordinate head: int(4 - log2(192 / N_l))."""
        return int(4 - math.log2(192.0 / self.grid[2]))

    def num_points(self) -> int:
        return self.grid[0] * self.grid[1] * self.grid[2]

    def hrnet_channels(self) -> List[int]:
        w = self.hrnet_width
        return [w, 2 * w, 4 * w, 8 * w]

    # ---- validation ----
    def validate(self) -> "Config":
        def fail(msg):
            raise ConfigError("snvc config: " + msg)

        def is_int(v):
            return isinstance(v, int) and not isinstance(v, bool)

        def is_num(v):
            return (isinstance(v, (int, float)) and not isinstance(v, bool)) and math.isfinite(v)

        def int_list(name, n):
            v = getattr(self, name)
            if not isinstance(v, (list, tuple)) or len(v) != n or not all(is_int(x) for x in v):
                fail(f"'{name}' must be a list of {n} integers, got {v!r}")

        def num_list(name, n):
            v = getattr(self, name)
            if not isinstance(v, (list, tuple)) or len(v) != n or not all(is_num(x) for x in v):
                fail(f"'{name}' must be a list of {n} finite numbers, got {v!r}")

        if self.model not in MODEL_NAMES:
            fail(f"'model' must be one of {', '.join(MODEL_NAMES)}, got {self.model!r}")
        if not isinstance(self.preset, str):
            fail(f"'preset' must be a string, got {self.preset!r}")
        for name in ("crop", "dim", "hrnet_width", "hrnet_blocks", "gn_groups", "num_parts"):
            v = getattr(self, name)
            if not is_int(v) or v <= 0:
                fail(f"'{name}' must be a positive integer, got {v!r}")
        if self.crop % 32 != 0:
            fail(f"crop {self.crop} must be divisible by 32 (HRNet features at crop/4, branches down to crop/32)")
        int_list("grid", 3)
        nh, nw, nl = self.grid
        for axis, n in zip(("N_h", "N_w", "N_l"), self.grid):
            if n <= 0 or n % 16 != 0:
                fail(f"grid {self.grid}: {axis} = {n} must be a positive multiple of 16 "
                     "(the 3D hourglass halves every axis four times)")
        if nw <= 16:
            fail(f"grid {self.grid}: N_w = {nw} must be > 16 (N_w <= 16 selects a different hourglass module "
                 "in the official code, spec §3.5)")
        if 3 * nw != 2 * nl:
            fail(f"grid {self.grid}: N_w:N_l must be 2:3 so that the coordinate head ends at a 6x4 map")
        m = math.log2(192.0 / nl)
        if abs(m - round(m)) > 1e-12:
            fail(f"grid {self.grid}: N_l = {nl} must be 192*2^m (48, 96, 192, 384, ...) so that the coordinate "
                 "head's int(4 - log2(192/N_l)) stride-2 blocks end at a 6x4 map")
        nds = self.coord_blocks()
        rows, cols = nl, nw
        for _ in range(1 + nds):
            rows, cols = (rows + 1) // 2, (cols + 1) // 2
        if nds < 0 or (rows, cols) != (6, 4):
            fail(f"grid {self.grid}: the coordinate head ends at {rows}x{cols}, not 6x4")
        for name in ("x_range", "y_range", "z_range"):
            num_list(name, 2)
            lo, hi = getattr(self, name)
            if not lo < hi:
                fail(f"'{name}' {getattr(self, name)} must be [min, max] with min < max")
        num_list("grid_range", 3)
        if not all(v > 0 for v in self.grid_range):
            fail(f"'grid_range' {self.grid_range} must be positive extents [H_r, W_r, L_r]")
        int_list("hrnet_modules", 3)
        if not all(v > 0 for v in self.hrnet_modules):
            fail(f"'hrnet_modules' {self.hrnet_modules} must be positive (modules in stage 2, 3, 4)")
        if self.norm not in ("bn", "gn"):
            fail(f"'norm' must be 'bn' or 'gn', got {self.norm!r}")
        if self.norm == "gn":
            for what, c in (("dim", self.dim), ("hourglass width 2*dim", 2 * self.dim), ("conv5/hm1 width", 64),
                            ("hm1 inner width", 128)):
                if c % self.gn_groups != 0:
                    fail(f"norm 'gn' with gn_groups {self.gn_groups}: {what} = {c} is not divisible by gn_groups")
        if self.num_parts > 9:
            fail(f"num_parts {self.num_parts} must be <= 9 (the 9 box points of spec §4.3)")
        num_list("img_mean", 3)
        num_list("img_std", 3)
        if not all(v > 0 for v in self.img_std):
            fail(f"'img_std' {self.img_std} must be positive")
        return self



def preset(name: str) -> Config:
    if name == "paper":
        return Config().validate()
    if name == "tiny":
        return Config(preset="tiny", crop=128, grid=[16, 32, 48], dim=16, hrnet_width=16).validate()
    raise ConfigError(f"snvc config: unknown preset {name!r} (known: paper, tiny)")
