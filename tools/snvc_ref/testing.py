"""Helpers for tests: official-format checkpoints written by our reference, and an official-style save_config.py."""
import sys
import types

import torch

from .config import Config
from .model import VernierScale


def random_official_checkpoint(cfg: Config, path, seed=0, extra_state=None, with_easydict=True):
    """Random-weight reference model saved as the official trainer would: {'state_dict', 'epoch', ...}.
    With with_easydict, an easydict.EasyDict object (a class that will not exist when loading) is stored too,
    which forces the permissive unpickler path. Returns the state_dict."""
    torch.manual_seed(seed)
    model = VernierScale(cfg)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
                m.running_mean.uniform_(-0.5, 0.5)
                m.running_var.uniform_(0.5, 2.0)
                m.num_batches_tracked.fill_(1234)
    sd = model.state_dict()
    ckpt = {"epoch": 80, "state_dict": sd, "best_perf": 0.5}
    if extra_state:
        ckpt["state_dict"] = type(sd)(list(sd.items()) + list(extra_state.items()))
    fake = None
    if with_easydict:
        fake = types.ModuleType("easydict")

        class EasyDict(dict):
            pass
        EasyDict.__module__ = "easydict"
        EasyDict.__qualname__ = "EasyDict"
        fake.EasyDict = EasyDict
        sys.modules["easydict"] = fake
        ckpt["cfg"] = EasyDict(gn=cfg.norm == "gn", lr=0.001)
    try:
        torch.save(ckpt, path)
    finally:
        if fake is not None:
            del sys.modules["easydict"]
    return ckpt["state_dict"]


def official_save_config(cfg: Config, gn=None, **overrides):
    """Text of a save_config.py in the official style (EasyDict cfg, HRNet sub-config, training fields)."""
    w = cfg.hrnet_width
    gn = (cfg.norm == "gn") if gn is None else gn
    lines = f'''import os
import numpy as np
from easydict import EasyDict as edict
import torch  # stubbed by the converter

cfg = edict()
cfg.vernier_type = 'BEV_type3'
cfg.usage = 'inference'
cfg.sup_type = 'real'
cfg.save = True
cfg.pred_type = ['all_parts']
cfg.valid_classes = [2]
cfg.num_parts = {cfg.num_parts}
cfg.grid_resolution = {list(cfg.grid)}
cfg.n_sample_h, cfg.n_sample_w, cfg.n_sample_l = cfg.grid_resolution
cfg.resolution = [{cfg.crop}, {cfg.crop}]
cfg.aspect_ratio = 1.0
cfg.x_range = {list(cfg.x_range)}
cfg.y_range = {list(cfg.y_range)}
cfg.z_range = {list(cfg.z_range)}
cfg.grid_range = {list(cfg.grid_range)}
cfg.spacing = [(cfg.y_range[1] - cfg.y_range[0]) / (cfg.n_sample_h - 1),
               (cfg.x_range[1] - cfg.x_range[0]) / (cfg.n_sample_w - 1),
               (cfg.z_range[1] - cfg.z_range[0]) / (cfg.n_sample_l - 1)]
cfg.sigma = 2
cfg.img_mean = np.array({list(cfg.img_mean)})
cfg.img_std = {list(cfg.img_std)}
cfg.gn = {gn}
cfg.rot_aug = True; cfg.loc_aug = True; cfg.dim_aug = False
cfg.std_rot = 5.0; cfg.std_loc = [0.3, 0.1, 0.3]; cfg.std_dim = 0.1
cfg.check_fov = False; cfg.augment = True; cfg.augment_times = 2
cfg.depth_range = [0., 60.]; cfg.grid_type = '2D'
cfg.depth_folder = os.path.join('..', 'depth')
cfg.backbone = 'hrnet'
cfg.hrnet = edict()
cfg.hrnet.name = 'hrnet-w{w}'
cfg.hrnet.head_type = 'default'
cfg.hrnet.output_channel = {w}
cfg.hrnet.pre_trained_path = torch.load
cfg.hrnet.extra = {{
    'stage1': {{'num_modules': 1, 'num_branches': 1, 'block': 'BOTTLENECK', 'num_blocks': [4], 'num_channels': [64]}},
    'stage2': {{'NUM_MODULES': {cfg.hrnet_modules[0]}, 'NUM_BRANCHES': 2, 'BLOCK': 'BASIC',
               'NUM_BLOCKS': {[cfg.hrnet_blocks] * 2}, 'NUM_CHANNELS': {[w, 2 * w]}, 'FUSE_METHOD': 'SUM'}},
    'stage3': {{'NUM_MODULES': {cfg.hrnet_modules[1]}, 'NUM_BRANCHES': 3, 'BLOCK': 'BASIC',
               'NUM_BLOCKS': {[cfg.hrnet_blocks] * 3}, 'NUM_CHANNELS': {[w, 2 * w, 4 * w]}, 'FUSE_METHOD': 'SUM'}},
    'stage4': {{'NUM_MODULES': {cfg.hrnet_modules[2]}, 'NUM_BRANCHES': 4, 'BLOCK': 'BASIC',
               'NUM_BLOCKS': {[cfg.hrnet_blocks] * 4}, 'NUM_CHANNELS': {[w, 2 * w, 4 * w, 8 * w]},
               'FUSE_METHOD': 'SUM'}},
}}
cfg.hrfeat = cfg.hrnet
'''
    for k, v in overrides.items():
        lines += f"cfg.{k} = {v!r}\n"
    return lines
