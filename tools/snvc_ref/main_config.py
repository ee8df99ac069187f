"""Hyper-parameters of the SNVC main-scale network M (docs/spec/main_scale.md §1, §12), JSON schema shared with C++.

A weight file stores ``to_json()`` under safetensors ``__metadata__["snvc_config"]`` ("model": "snvc-m"). Every key of
KEYS is required in a file; presets fill them in code.

Presets
* "D"    — the DSGN car config (docs/spec/main_scale.md §1): 384x1248, 48 coarse planes, 192x20x304 grid, 3 classes
           (Ped, Car, Cyc).
* "S"    — the SNVC 60 m range (docs/spec/main_scale.md §12.1): bottom 320 rows padded to 1280, 72 planes, 288x20x304
           grid, **car only (K = 1)** (the spec's 17.23 M-parameter figure is the car-only head).
* "tiny" — R-tiny (docs/spec/main_scale.md §12.2): image x1/3 padded to 128x416, 16 planes, 64x8x64 grid, car only
           (K = 1).

Derived quantities (methods):
* Kc = depth_planes / disp_downsample (coarse planes); feature stride is fixed at 4 (H4 = H/4, W4 = W/4).
* coarse plane depth z_k = depth_interval * (disp_downsample * (Kc - 1 - k + 0.5) + depth_min_intervals)
  (D: 40.0 - 0.8 k, k = 0 far).
* depth label d_j = depth_interval * (depth_planes - 1 - j + depth_min_intervals) (D: 40.2 - 0.2 j).
* plane shift s_k = fub / (4 z_k) feature pixels, fub = f_u * b of the network input (scaled) camera.
* grid (Z, Y, X) = (z range / vz, y range / vy, x range / vx) (voxel = [vx, vy, vz]); D: 192 x 20 x 304.
  Voxel centres: X = x_min + vx (ix + 0.5); Y = y_max - vy (iy + 0.5) (index 0 lowest, y down);
  Z = z_max - vz (iz + 0.5) (index 0 far).
* BEV channels = conv3d_dim * (Y / 4); GV_raw channels = res_dim + 1 + sem_width; PSV channels = 2 * stereo_width.
* spp_in = w2 + w3 + w4 + 4 * spp_width (the 512 of D).
* GroupNorm groups of a C-channel norm: gcd(C, gn_groups) (= 32 for every D width). norm "bn" = BatchNorm.
* Image preprocessing: the KITTI image (H0 x W0) is resized by image_scale to Hs = round(s H0), Ws = round(s W0);
  with crop_rows > 0 only the bottom crop_rows rows are kept (crop offset y0 = max(0, Hs - crop_rows) scaled
  pixels, else y0 = 0); it is normalised and zero-padded right/bottom to input_hw. The network camera is
  P_net = [[s,0,0],[0,s,-y0],[0,0,1]] @ P (rows 0-1 scaled by s, then row 1 -= y0 * row 2).
"""
import copy
import json
import math
from dataclasses import dataclass, field, asdict
from typing import List

from .config_json import JsonConfig

MODEL_NAME = "snvc-m"

KEYS = ("model", "preset", "input_hw", "image_scale", "crop_rows", "stem", "stage_widths", "stage_blocks",
        "spp_kernels", "spp_width", "stereo_hidden", "stereo_width", "sem_hidden", "sem_width", "depth_planes",
        "depth_interval", "depth_min_intervals", "disp_downsample", "grid_x", "grid_y", "grid_z", "voxel",
        "res_dim", "conv3d_dim", "bev_dim", "num_classes", "class_names", "anchor_sizes", "anchor_y",
        "num_headings", "norm", "gn_groups", "align_corners", "score_threshold", "pre_nms_top", "nms_threshold",
        "max_boxes", "img_mean", "img_std")

FEATURE_STRIDE = 4


class MainConfigError(ValueError):
    """A config M cannot run, or a malformed config file; the message names the field."""


@dataclass
class MainConfig(JsonConfig):
    KEYS = KEYS
    ERROR = MainConfigError
    LABEL = "snvc-m config"

    model: str = MODEL_NAME
    preset: str = "D"
    input_hw: List[int] = field(default_factory=lambda: [384, 1248])
    image_scale: float = 1.0
    crop_rows: int = 0
    stem: int = 64
    stage_widths: List[int] = field(default_factory=lambda: [32, 64, 128, 192])
    stage_blocks: List[int] = field(default_factory=lambda: [3, 6, 12, 4])
    spp_kernels: List[int] = field(default_factory=lambda: [64, 32, 16, 8])
    spp_width: int = 32
    stereo_hidden: int = 256
    stereo_width: int = 32
    sem_hidden: int = 64
    sem_width: int = 32
    depth_planes: int = 192
    depth_interval: float = 0.2
    depth_min_intervals: int = 10
    disp_downsample: int = 4
    grid_x: List[float] = field(default_factory=lambda: [-30.4, 30.4])
    grid_y: List[float] = field(default_factory=lambda: [-1.0, 3.0])
    grid_z: List[float] = field(default_factory=lambda: [2.0, 40.4])
    voxel: List[float] = field(default_factory=lambda: [0.2, 0.2, 0.2])
    res_dim: int = 64
    conv3d_dim: int = 64
    bev_dim: int = 128
    num_classes: int = 3
    class_names: List[str] = field(default_factory=lambda: ["Pedestrian", "Car", "Cyclist"])
    anchor_sizes: List[List[float]] = field(default_factory=lambda: [[1.73, 0.6, 0.8], [1.56, 1.6, 3.9],
                                                                     [1.73, 0.6, 1.76]])
    anchor_y: List[float] = field(default_factory=lambda: [0.74, 0.825, 0.74])
    num_headings: int = 4
    norm: str = "gn"
    gn_groups: int = 32
    align_corners: bool = True
    score_threshold: float = 0.05
    pre_nms_top: int = 300
    nms_threshold: float = 0.6
    max_boxes: int = 30
    img_mean: List[float] = field(default_factory=lambda: [0.485, 0.456, 0.406])
    img_std: List[float] = field(default_factory=lambda: [0.229, 0.224, 0.225])

    # ------------------------------------------------------------------ derived
    def feat_hw(self):
        return self.input_hw[0] // FEATURE_STRIDE, self.input_hw[1] // FEATURE_STRIDE

    def coarse_planes(self) -> int:
        return self.depth_planes // self.disp_downsample

    def plane_depths(self) -> List[float]:
        kc = self.coarse_planes()
        return [self.depth_interval * (self.disp_downsample * (kc - 1 - k + 0.5) + self.depth_min_intervals)
                for k in range(kc)]

    def depth_labels(self) -> List[float]:
        return [self.depth_interval * (self.depth_planes - 1 - j + self.depth_min_intervals)
                for j in range(self.depth_planes)]

    def plane_shifts(self, fub: float) -> List[float]:
        return [fub / (FEATURE_STRIDE * z) for z in self.plane_depths()]

    def grid_size(self):
        """(Z, Y, X) voxel counts."""
        def n(r, v):
            return int(round((r[1] - r[0]) / v))
        return n(self.grid_z, self.voxel[2]), n(self.grid_y, self.voxel[1]), n(self.grid_x, self.voxel[0])

    def voxel_centres(self):
        """(X [X], Y [Y], Z [Z]) lists of voxel-centre coordinates in the grid's index order."""
        nz, ny, nx = self.grid_size()
        vx, vy, vz = self.voxel
        xs = [self.grid_x[0] + vx * (i + 0.5) for i in range(nx)]
        ys = [self.grid_y[1] - vy * (i + 0.5) for i in range(ny)]
        zs = [self.grid_z[1] - vz * (i + 0.5) for i in range(nz)]
        return xs, ys, zs

    def psv_channels(self) -> int:
        return 2 * self.stereo_width

    def gv_raw_channels(self) -> int:
        return self.res_dim + 1 + self.sem_width

    def bev_channels(self) -> int:
        return self.conv3d_dim * (self.grid_size()[1] // 4)

    def spp_in_channels(self) -> int:
        w = self.stage_widths
        return w[1] + w[2] + w[3] + 4 * self.spp_width

    def reg_channels(self) -> int:
        return self.num_classes * (6 + self.num_headings)

    def cls_channels(self) -> int:
        return self.num_headings * self.num_classes

    def groups(self, c: int) -> int:
        return math.gcd(c, self.gn_groups)

    def crop_offset(self, orig_h: int) -> int:
        """Rows (in scaled pixels) removed from the top of the scaled image: max(0, Hs - crop_rows), or 0."""
        if self.crop_rows <= 0:
            return 0
        return max(0, int(round(orig_h * self.image_scale)) - self.crop_rows)

    # ------------------------------------------------------------------ validation
    def validate(self) -> "MainConfig":
        def fail(msg):
            raise MainConfigError("snvc-m config: " + msg)

        def is_int(v):
            return isinstance(v, int) and not isinstance(v, bool)

        def is_num(v):
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

        def pos_int(name):
            v = getattr(self, name)
            if not is_int(v) or v <= 0:
                fail(f"'{name}' must be a positive integer, got {v!r}")

        def int_list(name, n):
            v = getattr(self, name)
            if not isinstance(v, (list, tuple)) or len(v) != n or not all(is_int(x) and x > 0 for x in v):
                fail(f"'{name}' must be a list of {n} positive integers, got {v!r}")

        def num_list(name, n):
            v = getattr(self, name)
            if not isinstance(v, (list, tuple)) or len(v) != n or not all(is_num(x) for x in v):
                fail(f"'{name}' must be a list of {n} finite numbers, got {v!r}")

        if self.model != MODEL_NAME:
            fail(f"'model' must be '{MODEL_NAME}', got {self.model!r}")
        if not isinstance(self.preset, str):
            fail(f"'preset' must be a string, got {self.preset!r}")
        int_list("input_hw", 2)
        h, w = self.input_hw
        if h % 4 or w % 4:
            fail(f"'input_hw' {self.input_hw} must be divisible by 4 (feature stride 4)")
        if not is_num(self.image_scale) or not self.image_scale > 0:
            fail(f"'image_scale' must be a positive number, got {self.image_scale!r}")
        if not is_int(self.crop_rows) or self.crop_rows < 0:
            fail(f"'crop_rows' must be an integer >= 0, got {self.crop_rows!r}")
        if self.crop_rows > h:
            fail(f"'crop_rows' {self.crop_rows} exceeds input_hw rows {h}")
        for name in ("stem", "spp_width", "stereo_hidden", "stereo_width", "sem_hidden", "sem_width",
                     "depth_planes", "depth_min_intervals", "disp_downsample", "res_dim", "conv3d_dim", "bev_dim",
                     "num_classes", "num_headings", "gn_groups", "pre_nms_top", "max_boxes"):
            if name == "depth_min_intervals":
                v = self.depth_min_intervals
                if not is_int(v) or v < 0:
                    fail(f"'depth_min_intervals' must be an integer >= 0, got {v!r}")
                continue
            pos_int(name)
        int_list("stage_widths", 4)
        int_list("stage_blocks", 4)
        int_list("spp_kernels", 4)
        h4, w4 = h // 4, w // 4
        for k in self.spp_kernels:
            if k > h4 or k > w4:
                fail(f"'spp_kernels' {self.spp_kernels}: kernel {k} exceeds the 1/4-resolution map {h4}x{w4}")
        if not is_num(self.depth_interval) or not self.depth_interval > 0:
            fail(f"'depth_interval' must be a positive number, got {self.depth_interval!r}")
        if self.depth_planes % self.disp_downsample:
            fail(f"'depth_planes' {self.depth_planes} must be divisible by disp_downsample {self.disp_downsample}")
        kc = self.coarse_planes()
        for what, n in (("coarse planes Kc = depth_planes/disp_downsample", kc), ("input rows/4", h4),
                        ("input cols/4", w4)):
            if n % 4:
                fail(f"stereo volume: {what} = {n} must be divisible by 4 (two stride-2 hourglass levels)")
        if min(self.plane_depths()) <= 0:
            fail("'depth_min_intervals' gives a non-positive nearest plane depth")
        for name in ("grid_x", "grid_y", "grid_z"):
            num_list(name, 2)
            lo, hi = getattr(self, name)
            if not lo < hi:
                fail(f"'{name}' {getattr(self, name)} must be [min, max] with min < max")
        num_list("voxel", 3)
        if not all(v > 0 for v in self.voxel):
            fail(f"'voxel' {self.voxel} must be positive [vx, vy, vz]")
        for name, r, v in (("grid_x", self.grid_x, self.voxel[0]), ("grid_y", self.grid_y, self.voxel[1]),
                           ("grid_z", self.grid_z, self.voxel[2])):
            n = (r[1] - r[0]) / v
            if abs(n - round(n)) > 1e-6 or round(n) < 1:
                fail(f"'{name}' {r}: extent is not a whole number of voxels of {v} m")
        for axis, n in zip("ZYX", self.grid_size()):
            if n % 4:
                fail(f"grid {axis} = {n} voxels must be divisible by 4 (3D hourglass; y pools by 4)")
        if self.grid_z[0] <= 0:
            fail(f"'grid_z' {self.grid_z} must lie in front of the camera (z_min > 0)")
        k = self.num_classes
        if (not isinstance(self.class_names, (list, tuple)) or len(self.class_names) != k or
                not all(isinstance(s, str) and s for s in self.class_names)):
            fail(f"'class_names' must be a list of {k} non-empty strings, got {self.class_names!r}")
        if (not isinstance(self.anchor_sizes, (list, tuple)) or len(self.anchor_sizes) != k or
                not all(isinstance(a, (list, tuple)) and len(a) == 3 and all(is_num(x) and x > 0 for x in a)
                        for a in self.anchor_sizes)):
            fail(f"'anchor_sizes' must be {k} positive [h, w, l] triples, got {self.anchor_sizes!r}")
        num_list("anchor_y", k)
        if self.norm not in ("bn", "gn"):
            fail(f"'norm' must be 'bn' or 'gn', got {self.norm!r}")
        if not isinstance(self.align_corners, bool):
            fail(f"'align_corners' must be true or false, got {self.align_corners!r}")
        for name in ("score_threshold", "nms_threshold"):
            v = getattr(self, name)
            if not is_num(v) or not 0 <= v <= 1:
                fail(f"'{name}' must be a number in [0, 1], got {v!r}")
        num_list("img_mean", 3)
        num_list("img_std", 3)
        if not all(v > 0 for v in self.img_std):
            fail(f"'img_std' {self.img_std} must be positive")
        return self



CAR_ONLY = dict(num_classes=1, class_names=["Car"], anchor_sizes=[[1.56, 1.6, 3.9]], anchor_y=[0.825])


def main_preset(name: str) -> MainConfig:
    if name == "D":
        return MainConfig().validate()
    if name == "S":
        return MainConfig(preset="S", input_hw=[320, 1280], crop_rows=320, depth_planes=288,
                          grid_z=[2.0, 59.6], **copy.deepcopy(CAR_ONLY)).validate()
    if name == "tiny":
        return MainConfig(preset="tiny", input_hw=[128, 416], image_scale=0.3333333333, stem=16,
                          stage_widths=[16, 32, 64, 64], stage_blocks=[1, 2, 2, 1], spp_kernels=[32, 16, 8, 4],
                          spp_width=16, stereo_hidden=64, stereo_width=16, sem_hidden=32, sem_width=16,
                          depth_planes=64, depth_interval=0.5, depth_min_intervals=4, grid_x=[-16.0, 16.0],
                          grid_y=[-1.0, 3.0], grid_z=[2.0, 34.0], voxel=[0.5, 0.5, 0.5], res_dim=32,
                          conv3d_dim=32, bev_dim=64, **copy.deepcopy(CAR_ONLY)).validate()
    raise MainConfigError(f"snvc-m config: unknown preset {name!r} (known: D, S, tiny)")


PRESETS = ("D", "S", "tiny")
