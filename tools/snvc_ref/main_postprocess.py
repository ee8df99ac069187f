"""Post-processing reference of M (docs/spec/main_scale.md §8, §9), numpy, float64 throughout (inputs are the float32
head outputs).

postprocess(cfg, bbox_cls [A*K, Zb, Xb], bbox_reg [K*(6+A), Zb, Xb], P2_net (3x4), orig_hw=(H0, W0), crop_y0=0)
-> list of dicts {class (index), name, score, h, w, l, x, y (bottom), z, ry, alpha, box2d (x1, y1, x2, y2)}.

1. score[i, j, a, c] = sigmoid(bbox_cls[a*K + c, i, j]) (float64; row i = BEV row = Z index, col j = X index).
2. Candidates: score > score_threshold. Order: descending score, ties by the flat index ((i*Xb + j)*A + a)*K + c
   ascending (a stable sort of the flat array by -score); keep the first pre_nms_top. No candidate -> no output
   (the original's forced dummy candidate is dropped again by its own step 5, so it is omitted).
3. Decode (reg channel c*(6+A) + t): theta = 2*pi*a/A + (pi/A)*tanh(r_a) (= pi/4 for A = 4,
   docs/spec/main_scale.md §8); (h, w, l) = anchor_c * exp(dh, dw, dl); centre = (x_j + dx, y_c + dy, z_i + dz) with
   x_j = x_min + vx (j + 0.5), z_i = z_max - vz (i + 0.5), y_c = anchor_y[c]; y (KITTI, bottom) = centre_y + h/2;
   ry = theta wrapped to (-pi, pi]; alpha = ry - atan2(x, z) wrapped to (-pi, pi].
4. 2D box: the 8 corners (docs/spec/main_scale.md §8 order; object (x_o, z_o) = (+-l/2, +-w/2), y_o = +h/2 bottom,
   -h/2 top, rotated by x = cos*x_o + sin*z_o, z = -sin*x_o + cos*z_o around the geometric centre) projected with
   the NETWORK camera P2_net to input pixels (u, v) = (u'/w', v'/w'), converted to ORIGINAL image pixels
   u0 = u / image_scale, v0 = (v + crop_y0) / image_scale (crop_y0 = rows removed from the top of the scaled image,
   cfg.crop_offset(H0)), min/max, clipped to [0, W0 - 1] x [0, H0 - 1].
5. Per class, greedy rotated BEV NMS in candidate order: a box is suppressed when its IoU with an already kept box of
   the same class is > nms_threshold. IoU from the true footprints (x, z)-quads, Sutherland-Hodgman clipping.
6. Survivors (candidate order, all classes): if more than max_boxes, keep score >= max(score_threshold, the
   max_boxes-th highest score) (ties may keep more); else keep score >= score_threshold. Output order = candidate
   order (score descending, ties by flat index).
"""
import math

import numpy as np


def wrap_angle(a):
    """Wrap to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2 * math.pi)
    if a <= 0:
        a += 2 * math.pi
    return a - math.pi


def footprint(x, z, w, l, ry):
    """BEV (x, z) corners of a box, object corners (l/2, w/2), (l/2, -w/2), (-l/2, -w/2), (-l/2, w/2)."""
    c, s = math.cos(ry), math.sin(ry)
    pts = []
    for xo, zo in ((l / 2, w / 2), (l / 2, -w / 2), (-l / 2, -w / 2), (-l / 2, w / 2)):
        pts.append((x + c * xo + s * zo, z - s * xo + c * zo))
    return pts


def polygon_area(p):
    """Signed shoelace area (positive = counter-clockwise)."""
    a = 0.0
    n = len(p)
    for i in range(n):
        x0, y0 = p[i]
        x1, y1 = p[(i + 1) % n]
        a += x0 * y1 - x1 * y0
    return 0.5 * a


def _ccw(p):
    return list(p) if polygon_area(p) >= 0 else list(reversed(p))


def clip_polygon(subject, clip):
    """Sutherland-Hodgman: the part of polygon `subject` inside the convex polygon `clip` (both CCW)."""
    out = list(subject)
    n = len(clip)
    for i in range(n):
        if not out:
            break
        ax, ay = clip[i]
        bx, by = clip[(i + 1) % n]
        ex, ey = bx - ax, by - ay

        def side(p):
            return ex * (p[1] - ay) - ey * (p[0] - ax)  # >= 0: left of the edge = inside (CCW)

        inp = out
        out = []
        m = len(inp)
        for j in range(m):
            cur, prev = inp[j], inp[j - 1]
            sc, sp = side(cur), side(prev)
            if sc >= 0:
                if sp < 0:
                    t = sp / (sp - sc)
                    out.append((prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])))
                out.append(cur)
            elif sp >= 0:
                t = sp / (sp - sc)
                out.append((prev[0] + t * (cur[0] - prev[0]), prev[1] + t * (cur[1] - prev[1])))
    return out


def rotated_iou(b1, b2):
    """BEV IoU of boxes given as (x, z, w, l, ry) (true footprints)."""
    x1, z1, w1, l1, r1 = b1
    x2, z2, w2, l2, r2 = b2
    if math.hypot(x1 - x2, z1 - z2) > 0.5 * (math.hypot(w1, l1) + math.hypot(w2, l2)):
        return 0.0
    p1 = _ccw(footprint(x1, z1, w1, l1, r1))
    p2 = _ccw(footprint(x2, z2, w2, l2, r2))
    inter = clip_polygon(p1, p2)
    ai = abs(polygon_area(inter)) if len(inter) >= 3 else 0.0
    a1, a2 = w1 * l1, w2 * l2
    union = a1 + a2 - ai
    return ai / union if union > 0 else 0.0


def nms(boxes, scores, threshold):
    """Greedy NMS over boxes already in processing order (index order); returns kept indices. `scores` is unused
    except for documentation symmetry (the caller orders the boxes)."""
    keep = []
    for i, b in enumerate(boxes):
        if all(rotated_iou(boxes[k], b) <= threshold for k in keep):
            keep.append(i)
    return keep


def corners3d(x, yc, z, h, w, l, ry):
    c, s = math.cos(ry), math.sin(ry)
    out = []
    for yo in (h / 2, -h / 2):
        for xo, zo in ((l / 2, w / 2), (l / 2, -w / 2), (-l / 2, -w / 2), (-l / 2, w / 2)):
            out.append((x + c * xo + s * zo, yc + yo, z - s * xo + c * zo))
    return np.array(out, dtype=np.float64)


def box2d(cfg, P2, corners, orig_hw, crop_y0):
    P = np.asarray(P2, dtype=np.float64).reshape(3, 4)
    h0, w0 = orig_hw
    uvw = P @ np.concatenate([corners, np.ones((8, 1))], 1).T
    u = uvw[0] / uvw[2] / cfg.image_scale
    v = (uvw[1] / uvw[2] + crop_y0) / cfg.image_scale
    x1, x2 = np.clip([u.min(), u.max()], 0, w0 - 1)
    y1, y2 = np.clip([v.min(), v.max()], 0, h0 - 1)
    return [float(x1), float(y1), float(x2), float(y2)]


def postprocess(cfg, bbox_cls, bbox_reg, P2, orig_hw, crop_y0=0):
    cls = np.asarray(bbox_cls, dtype=np.float64)
    reg = np.asarray(bbox_reg, dtype=np.float64)
    A, K = cfg.num_headings, cfg.num_classes
    _, zb, xb = cls.shape
    # [A*K, Zb, Xb] -> [Zb, Xb, A, K] -> flat index ((i*Xb + j)*A + a)*K + c
    scores = 1.0 / (1.0 + np.exp(-cls.reshape(A, K, zb, xb).transpose(2, 3, 0, 1).ravel()))
    cand = np.nonzero(scores > cfg.score_threshold)[0]
    order = cand[np.argsort(-scores[cand], kind="stable")][:cfg.pre_nms_top]
    xs, _, zs = cfg.voxel_centres()
    dets = []
    for f in order:
        c = int(f % K)
        a = int((f // K) % A)
        j = int((f // (K * A)) % xb)
        i = int(f // (K * A * xb))
        t = reg[c * (6 + A):(c + 1) * (6 + A), i, j]
        ah, aw, al = cfg.anchor_sizes[c]
        theta = 2 * math.pi * a / A + (math.pi / A) * math.tanh(t[6 + a])
        h, w, l = ah * math.exp(t[3]), aw * math.exp(t[4]), al * math.exp(t[5])
        x, yc, z = xs[j] + t[0], cfg.anchor_y[c] + t[1], zs[i] + t[2]
        ry = wrap_angle(theta)
        dets.append(dict(cls=c, flat=int(f), score=float(scores[f]), h=h, w=w, l=l, x=x, yc=yc, y=yc + h / 2,
                         z=z, ry=ry))
    keep = []
    for c in range(K):
        idx = [n for n, d in enumerate(dets) if d["cls"] == c]
        kept = nms([(dets[n]["x"], dets[n]["z"], dets[n]["w"], dets[n]["l"], dets[n]["ry"]) for n in idx],
                   None, cfg.nms_threshold)
        keep += [idx[k] for k in kept]
    keep.sort()
    surv = [dets[n] for n in keep]
    if len(surv) > cfg.max_boxes:
        kth = sorted((d["score"] for d in surv), reverse=True)[cfg.max_boxes - 1]
        lim = max(cfg.score_threshold, kth)
    else:
        lim = cfg.score_threshold
    out = []
    for d in surv:
        if d["score"] < lim:
            continue
        corners = corners3d(d["x"], d["yc"], d["z"], d["h"], d["w"], d["l"], d["ry"])
        out.append({"class": d["cls"], "name": cfg.class_names[d["cls"]], "score": d["score"], "h": d["h"],
                    "w": d["w"], "l": d["l"], "x": d["x"], "y": d["y"], "z": d["z"], "ry": d["ry"],
                    "alpha": wrap_angle(d["ry"] - math.atan2(d["x"], d["z"])),
                    "box2d": box2d(cfg, P2, corners, orig_hw, crop_y0), "flat": d["flat"]})
    return out


def boxes_array(dets):
    """-> float32 [M, 9] (class, score, h, w, l, x, y, z, ry) and [M, 5] (alpha, x1, y1, x2, y2)."""
    a = np.array([[d["class"], d["score"], d["h"], d["w"], d["l"], d["x"], d["y"], d["z"], d["ry"]] for d in dets],
                 dtype=np.float32).reshape(-1, 9)
    b = np.array([[d["alpha"]] + d["box2d"] for d in dets], dtype=np.float32).reshape(-1, 5)
    return a, b
