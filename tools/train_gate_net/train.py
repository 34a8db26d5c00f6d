#!/usr/bin/python3
"""Train racetick's gate network (GateNet) from scratch on a gate_dataset (Ultralytics YOLO pose layout)
on the CPU, and export it to ONNX for OpenCV's dnn module.

GateNet: one small single-pass network on the letterboxed frame (640x360 -> 320x192, grey 114 padding,
RGB / 255, as racetick::dnn's adapters feed it). A strided conv backbone to stride 32, a top-down path
back to stride 8, and one head per stride-8 cell with two size slots (small / large gates, so a far gate
seen through a near one's opening keeps its own slot): objectness, box (centre offset, log size) and the
four inner corners TL TR BR BL relative to the box, each with a visibility logit. The exported graph
decodes to the Ultralytics YOLOv8 pose layout [1, 5 + 4*3, N] in input pixels, so
racetick::dnn::YoloPoseKeypoints (and GateNetDetector / GateNetKeypoints) read it unchanged.

  /usr/bin/python3 tools/train_gate_net/train.py --data DIR --out DIR [--iters N] [--batch B]
      [--seed S] [--threads T] [--budget-min M] [--neg-weight W] [--slot-band LO,HI]
      [--val-every N] [--export PATH] [--resume CKPT] [--export-only]

Seeded (torch, numpy, python); the machine's 2 cores are shared: run it with `nice`, it uses at most
--threads (default 1) threads. scripts/train_gate_net.sh renders the data and runs the shipped
model's command; docs/perception.md and data/models/gate_net.md have its figures.
"""
import argparse
import itertools
import json
import math
import os
import random
import sys
import time

import cv2
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

IN_W, IN_H = 320, 192
SRC_W, SRC_H = 640, 360
STRIDE = 8
GRID_W, GRID_H = IN_W // STRIDE, IN_H // STRIDE
SLOTS = 2
SLOT_BASE = (2.0, 8.0)  # box size prior per slot, in cells
SLOT_SPLIT_PX = 40.0  # boxes whose larger side (input px) is below this go to slot 0
# Boxes whose larger side falls in this band (input px) are positives in both slots: near the split the
# network cannot tell which slot a gate belongs to, and a slot trained as a negative there still fired
# with a box of the wrong size beside the right one (IoU below the NMS threshold: two boxes, one gate).
SLOT_BAND_PX = (28.0, 56.0)
SCALE = min(IN_W / SRC_W, IN_H / SRC_H)
PAD_X = (IN_W - round(SRC_W * SCALE)) // 2
PAD_Y = (IN_H - round(SRC_H * SCALE)) // 2


def letterbox(bgr):
    nw, nh = round(bgr.shape[1] * SCALE), round(bgr.shape[0] * SCALE)
    out = np.full((IN_H, IN_W, 3), 114, np.uint8)
    out[PAD_Y:PAD_Y + nh, PAD_X:PAD_X + nw] = cv2.resize(bgr, (nw, nh), interpolation=cv2.INTER_LINEAR)
    return out[:, :, ::-1].copy()  # RGB


def image_order(rows):
    """Relabel each row's corners as racetick's keypoint models label theirs
    (perception/detail/corner_order.hpp): clockwise on screen from the corner whose direction from
    the corners' mean is closest to the image's top-left diagonal. The dataset's labels follow the
    gate frame (its TL is the frame's top-left however the view is rolled); past 45 deg of roll a
    square opening gives no cue which corner that is, and a network trained on it returned corners
    half way between two labellings. The estimator tries every quarter turn of the labels."""
    if not len(rows):
        return rows
    kp = rows[:, 4:16].reshape(-1, 4, 3)
    c = kp[:, :, :2].mean(1, keepdims=True)
    ang = np.arctan2(kp[:, :, 1] - c[:, :, 1], kp[:, :, 0] - c[:, :, 0])
    idx = np.argsort(ang, axis=1, kind="stable")
    sorted_ang = np.take_along_axis(ang, idx, 1)
    d = np.abs(np.remainder(sorted_ang + 0.75 * math.pi + math.pi, 2 * math.pi) - math.pi)
    start = np.argmin(d, axis=1)
    order = np.take_along_axis(idx, (start[:, None] + np.arange(4)[None, :]) % 4, 1)
    out = rows.copy()
    out[:, 4:16] = np.take_along_axis(kp, order[:, :, None], 1).reshape(-1, 12)
    return out


def load_split(root, split, limit=0):
    """Images letterboxed (uint8 HWC RGB) and labels in input pixels: rows [cx cy w h x1 y1 v1 ... v4]."""
    img_dir = os.path.join(root, "images", split)
    lab_dir = os.path.join(root, "labels", split)
    names = sorted(os.listdir(img_dir))
    if limit:
        names = names[:limit]
    imgs = np.zeros((len(names), IN_H, IN_W, 3), np.uint8)
    labels = []
    t0 = time.time()
    for i, n in enumerate(names):
        imgs[i] = letterbox(cv2.imread(os.path.join(img_dir, n)))
        rows = []
        path = os.path.join(lab_dir, os.path.splitext(n)[0] + ".txt")
        if os.path.exists(path):
            for line in open(path):
                v = [float(x) for x in line.split()]
                if len(v) != 17:
                    continue
                r = np.array(v[1:], np.float32)
                r[[0, 4, 7, 10, 13]] = r[[0, 4, 7, 10, 13]] * SRC_W * SCALE + PAD_X
                r[[1, 5, 8, 11, 14]] = r[[1, 5, 8, 11, 14]] * SRC_H * SCALE + PAD_Y
                r[2] *= SRC_W * SCALE
                r[3] *= SRC_H * SCALE
                rows.append(r)
        labels.append(image_order(np.array(rows, np.float32).reshape(-1, 16)))
        if i % 500 == 0:
            sys.stderr.write(f"\rloading {split}: {i}/{len(names)} ({time.time() - t0:.0f} s)")
    sys.stderr.write(f"\rloading {split}: {len(names)} images ({time.time() - t0:.0f} s)\n")
    return imgs, labels


def conv(cin, cout, k=3, s=1):
    return nn.Sequential(nn.Conv2d(cin, cout, k, s, k // 2, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class Block(nn.Module):
    """Residual: 3x3 depthwise, 1x1 pointwise."""

    def __init__(self, c):
        super().__init__()
        self.dw = nn.Sequential(nn.Conv2d(c, c, 3, 1, 1, groups=c, bias=False), nn.BatchNorm2d(c))
        self.pw = conv(c, c, 1)

    def forward(self, x):
        return x + self.pw(self.dw(x))


class GateNet(nn.Module):
    def __init__(self):
        super().__init__()
        self.s4 = nn.Sequential(conv(3, 12, 3, 2), conv(12, 20, 3, 2), Block(20))  # 48x80
        self.s8 = nn.Sequential(conv(20, 32, 3, 2), Block(32), Block(32))  # 24x40
        self.s16 = nn.Sequential(conv(32, 56, 3, 2), Block(56), Block(56))  # 12x20
        self.s32 = nn.Sequential(conv(56, 88, 3, 2), Block(88), Block(88), Block(88))  # 6x10
        self.top32 = conv(88, 48, 1)
        self.lat16 = conv(56, 48, 1)
        self.mid16 = Block(48)
        self.lat8 = conv(32, 48, 1)
        self.head = nn.Sequential(Block(48), Block(48), conv(48, 48, 1))
        self.out = nn.Conv2d(48, SLOTS * 17, 1)
        self.export = False
        gy, gx = torch.meshgrid(torch.arange(GRID_H), torch.arange(GRID_W), indexing="ij")
        self.register_buffer("gx", gx.float().reshape(1, 1, -1), persistent=False)
        self.register_buffer("gy", gy.float().reshape(1, 1, -1), persistent=False)
        base = torch.tensor(SLOT_BASE).reshape(1, SLOTS, 1)
        self.register_buffer("base", base, persistent=False)

    def _p8(self, x):
        x8 = self.s8(self.s4(x))
        x16 = self.s16(x8)
        x32 = self.s32(x16)
        p16 = self.mid16(self.lat16(x16) + F.interpolate(self.top32(x32), scale_factor=2.0, mode="nearest"))
        return self.lat8(x8) + F.interpolate(p16, scale_factor=2.0, mode="nearest")

    def raw(self, x):
        o = self.out(self.head(self._p8(x)))  # [B, SLOTS*17, H, W]
        return o.reshape(o.shape[0], SLOTS, 17, GRID_H * GRID_W)

    def decode(self, r):
        """raw [B, S, 17, HW] -> boxes, score logit, keypoints, visibility logits, in input pixels."""
        cx = (self.gx + 0.5 + r[:, :, 0]) * STRIDE
        cy = (self.gy + 0.5 + r[:, :, 1]) * STRIDE
        w = torch.exp(r[:, :, 2].clamp(-6, 4)) * self.base * STRIDE
        h = torch.exp(r[:, :, 3].clamp(-6, 4)) * self.base * STRIDE
        kx = (cx.unsqueeze(2) + r[:, :, 5:13:2] * w.unsqueeze(2)).permute(0, 1, 3, 2)  # [B, S, HW, 4]
        ky = (cy.unsqueeze(2) + r[:, :, 6:13:2] * h.unsqueeze(2)).permute(0, 1, 3, 2)
        return cx, cy, w, h, r[:, :, 4], kx, ky, r[:, :, 13:17].permute(0, 1, 3, 2)

    def forward(self, x):
        if not self.export:
            return self.raw(x)
        # Export: [1, 17, SLOTS*HW]: cx cy w h score, then x y v per corner (YOLOv8 pose layout). Only
        # 3-D slices, element-wise ops and concats: what OpenCV 4.6's ONNX importer runs.
        o = self.out(self.head(self._p8(x))).reshape(1, SLOTS * 17, GRID_H * GRID_W)
        gx, gy = self.gx, self.gy
        per_slot = []
        for s in range(SLOTS):
            c = lambda j: o[:, s * 17 + j:s * 17 + j + 1, :]
            cx = (gx + 0.5 + c(0)) * STRIDE
            cy = (gy + 0.5 + c(1)) * STRIDE
            w = torch.exp(c(2)) * (SLOT_BASE[s] * STRIDE)
            h = torch.exp(c(3)) * (SLOT_BASE[s] * STRIDE)
            rows = [cx, cy, w, h, torch.sigmoid(c(4))]
            for k in range(4):
                rows += [cx + c(5 + 2 * k) * w, cy + c(6 + 2 * k) * h, torch.sigmoid(c(13 + k))]
            per_slot.append(torch.cat(rows, 1))
        return torch.cat(per_slot, 2)


def build_targets(labels, band=SLOT_BAND_PX):
    """Per image: positive cells (slot, cell) -> the label row; closest centre wins a contested cell."""
    B = len(labels)
    tgt = np.zeros((B, SLOTS, GRID_H * GRID_W, 16), np.float32)
    pos = np.zeros((B, SLOTS, GRID_H * GRID_W), np.float32)
    best = np.full((B, SLOTS, GRID_H * GRID_W), 1e9, np.float32)
    for b, rows in enumerate(labels):
        for r in rows:
            cx, cy, w, h = r[:4]
            if w < 1.5 or h < 1.5:
                continue
            side = max(w, h)
            slots = [0 if side < SLOT_SPLIT_PX else 1]
            if band[0] <= side <= band[1]:
                slots = [0, 1]
            gx, gy = cx / STRIDE - 0.5, cy / STRIDE - 0.5  # cell coordinates of the centre
            cells = itertools.product((math.floor(gy), math.floor(gy) + 1), (math.floor(gx), math.floor(gx) + 1))
            for s, (iy, ix) in itertools.product(slots, list(cells)):
                if not (0 <= ix < GRID_W and 0 <= iy < GRID_H):
                    continue
                d = (ix - gx) ** 2 + (iy - gy) ** 2
                c = iy * GRID_W + ix
                if d < best[b, s, c]:
                    best[b, s, c] = d
                    tgt[b, s, c] = r
                    pos[b, s, c] = 1.0
    return torch.from_numpy(tgt), torch.from_numpy(pos)


def loss_fn(model, r, tgt, pos, neg_weight=1.0):
    cx, cy, w, h, obj, kx, ky, vis = model.decode(r)
    npos = pos.sum().clamp(min=1.0)
    # Objectness: focal BCE over every cell and slot. Negatives weigh neg_weight: at 0.5 (the first
    # shipped models) a third of the boxes over the confidence threshold matched no gate.
    p = torch.sigmoid(obj)
    bce = F.binary_cross_entropy_with_logits(obj, pos, reduction="none")
    pt = torch.where(pos > 0, p, 1 - p)
    l_obj = (bce * (1 - pt) ** 2 * torch.where(pos > 0, 1.0, neg_weight)).sum() / npos * 4.0
    m = pos > 0
    if not m.any():
        return l_obj, {"obj": l_obj.item()}
    t = tgt[m]
    size = torch.maximum(t[:, 2], t[:, 3]).clamp(min=4.0)
    l_ctr = ((cx[m] - t[:, 0]).abs() + (cy[m] - t[:, 1]).abs()) / STRIDE
    l_wh = (torch.log(w[m] / t[:, 2].clamp(min=1.0)).abs() + torch.log(h[m] / t[:, 3].clamp(min=1.0)).abs())
    txy = t[:, 4:16].reshape(-1, 4, 3)
    v = txy[:, :, 2]
    kw = torch.where(v > 0, 1.0, 0.25)
    # Corner error in input pixels (so far, small gates count as much as near ones), plus relative.
    dk = (kx[m] - txy[:, :, 0]).abs() + (ky[m] - txy[:, :, 1]).abs()
    l_kp = ((dk / 2.0 + 8.0 * dk / size.unsqueeze(1)) * kw).sum(1) / 4.0
    l_vis = F.binary_cross_entropy_with_logits(vis[m], (v > 1.5).float(), reduction="none").mean(1)
    l_box = (l_ctr + l_wh).mean()
    l_kp = l_kp.mean()
    l_vis = l_vis.mean()
    total = l_obj + l_box + l_kp + 0.5 * l_vis
    return total, {"obj": l_obj.item(), "box": l_box.item(), "kp": l_kp.item(), "vis": l_vis.item()}


def augment(img, rows, rng):
    """Horizontal flip (the corners relabelled by image_order), brightness / contrast, colour jitter."""
    rows = rows.copy()
    if rng.random() < 0.5:
        img = img[:, ::-1]
        if len(rows):
            rows[:, 0] = IN_W - rows[:, 0]
            rows[:, 4:16:3] = IN_W - rows[:, 4:16:3]  # the corners' x
            rows = image_order(rows)  # a mirror runs them anticlockwise: relabel
    img = img.astype(np.float32)
    if rng.random() < 0.8:
        img = img * rng.uniform(0.7, 1.3) + rng.uniform(-25, 25)
        img = img * np.array([rng.uniform(0.85, 1.15) for _ in range(3)], np.float32)
    return np.clip(img, 0, 255), rows


def batches(imgs, labels, batch, rng):
    idx = np.arange(len(imgs))
    while True:
        rng.shuffle(idx)
        for k in range(0, len(idx) - batch + 1, batch):
            ims, labs = [], []
            for i in idx[k:k + batch]:
                im, lab = augment(imgs[i], labels[i], rng)
                ims.append(im)
                labs.append(lab)
            x = torch.from_numpy(np.stack(ims)).permute(0, 3, 1, 2).contiguous() / 255.0
            yield x, labs


def predict(model, imgs, conf=0.35, nms=0.45, batch=32):
    """Per image: detections in SOURCE pixels: (box x0 y0 x1 y1, score, corners 4x2, vis 4)."""
    model.eval()
    out = []
    with torch.no_grad():
        for k in range(0, len(imgs), batch):
            x = torch.from_numpy(imgs[k:k + batch].astype(np.float32)).permute(0, 3, 1, 2) / 255.0
            cx, cy, w, h, obj, kx, ky, vis = model.decode(model.raw(x))
            for b in range(x.shape[0]):
                s = torch.sigmoid(obj[b]).flatten().numpy()
                sel = np.nonzero(s >= conf)[0]
                boxes = [[float(cx[b].flatten()[i] - w[b].flatten()[i] / 2), float(cy[b].flatten()[i] - h[b].flatten()[i] / 2),
                          float(w[b].flatten()[i]), float(h[b].flatten()[i])] for i in sel]
                keep = cv2.dnn.NMSBoxes(boxes, s[sel].tolist(), conf, nms) if len(sel) else []
                dets = []
                kxb = kx[b].reshape(-1, 4).numpy()
                kyb = ky[b].reshape(-1, 4).numpy()
                for j in np.array(keep).reshape(-1):
                    i = sel[j]
                    x0, y0, bw, bh = boxes[j]
                    box = np.array([x0, y0, x0 + bw, y0 + bh])
                    box[[0, 2]] = (box[[0, 2]] - PAD_X) / SCALE
                    box[[1, 3]] = (box[[1, 3]] - PAD_Y) / SCALE
                    kp = np.stack([(kxb[i] - PAD_X) / SCALE, (kyb[i] - PAD_Y) / SCALE], 1)
                    dets.append((box, float(s[i]), kp))
                out.append(dets)
    model.train()
    return out


def iou(a, b):
    ix = min(a[2], b[2]) - max(a[0], b[0])
    iy = min(a[3], b[3]) - max(a[1], b[1])
    if ix <= 0 or iy <= 0:
        return 0.0
    inter = ix * iy
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def evaluate(model, imgs, labels):
    """The issue's figures on a labelled split: recall of gates with 4 visible corners and an opening
    >= 20 px wide (IoU > 0.5), precision (a detection overlapping no labelled gate by IoU > 0.3 is
    false), corner error median / p95 (source pixels) of the found eligible gates."""
    preds = predict(model, imgs)
    elig = found = ndet = false = 0
    errs = []
    for dets, rows in zip(preds, labels):
        gts = []
        for r in rows:
            box = np.array([r[0] - r[2] / 2, r[1] - r[3] / 2, r[0] + r[2] / 2, r[1] + r[3] / 2])
            box[[0, 2]] = (box[[0, 2]] - PAD_X) / SCALE
            box[[1, 3]] = (box[[1, 3]] - PAD_Y) / SCALE
            kp = r[4:16].reshape(4, 3)
            kpx = np.stack([(kp[:, 0] - PAD_X) / SCALE, (kp[:, 1] - PAD_Y) / SCALE], 1)
            width = 0.5 * (np.linalg.norm(kpx[1] - kpx[0]) + np.linalg.norm(kpx[2] - kpx[3]))
            gts.append((box, kpx, bool((kp[:, 2] > 1.5).all()) and width >= 20.0))
        ndet += len(dets)
        for d in dets:
            if not any(iou(d[0], g[0]) > 0.3 for g in gts):
                false += 1
        for g in gts:
            if not g[2]:
                continue
            elig += 1
            best, bi = 0.5, None
            for d in dets:
                u = iou(d[0], g[0])
                if u > best:
                    best, bi = u, d
            if bi is None:
                continue
            found += 1
            errs += list(np.linalg.norm(bi[2] - g[1], axis=1))
    errs = np.array(errs) if errs else np.array([np.nan])
    return {"recall": found / max(1, elig), "precision": 1 - false / max(1, ndet), "eligible": elig,
            "detections": ndet, "false": false, "corner_median_px": float(np.median(errs)),
            "corner_p95_px": float(np.percentile(errs, 95))}


def export_onnx(model, path, check_imgs):
    model.eval()
    model.export = True
    x = torch.from_numpy(check_imgs[:1].astype(np.float32)).permute(0, 3, 1, 2).contiguous() / 255.0
    torch.onnx.export(model, x, path, opset_version=12, input_names=["images"], output_names=["output0"],
                      do_constant_folding=True)
    # The exported model against torch's output, through OpenCV's dnn (the runtime racetick uses).
    net = cv2.dnn.readNetFromONNX(path)
    worst = 0.0
    for i in range(min(8, len(check_imgs))):
        xi = torch.from_numpy(check_imgs[i:i + 1].astype(np.float32)).permute(0, 3, 1, 2).contiguous() / 255.0
        with torch.no_grad():
            ref = model(xi).numpy()
        bgr = check_imgs[i][:, :, ::-1]
        net.setInput(cv2.dnn.blobFromImage(bgr, 1.0 / 255.0, (IN_W, IN_H), (0, 0, 0), True, False))
        got = net.forward()
        if got.shape != ref.shape:
            raise SystemExit(f"export check: OpenCV output {got.shape} != torch {ref.shape}")
        conf = ref[0, 4] > 0.3
        worst = max(worst, float(np.abs(got - ref)[:, :, conf].max()) if conf.any() else 0.0,
                    float(np.abs(got[0, 4] - ref[0, 4]).max()))
    model.export = False
    model.train()
    return worst


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--iters", type=int, default=6000)
    ap.add_argument("--batch", type=int, default=24)
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--budget-min", type=float, default=0.0,
                    help="wall-clock cap: the schedule runs on max(iteration, time) progress and stops at it")
    ap.add_argument("--neg-weight", type=float, default=1.0, help="objectness loss weight of negative cells")
    ap.add_argument("--slot-band", default=f"{SLOT_BAND_PX[0]:g},{SLOT_BAND_PX[1]:g}",
                    help="larger box side (input px) range whose gates are positives in both size slots; "
                         "'0,0' for none")
    ap.add_argument("--val-every", type=int, default=1000)
    ap.add_argument("--val-limit", type=int, default=400)
    ap.add_argument("--train-limit", type=int, default=0)
    ap.add_argument("--export", default="")
    ap.add_argument("--resume", default="")
    ap.add_argument("--export-only", action="store_true")
    a = ap.parse_args()
    band = tuple(float(v) for v in a.slot_band.split(","))
    if len(band) != 2:
        raise SystemExit(f"--slot-band: expected two numbers 'lo,hi', got {a.slot_band!r}")
    # One thread by default: on the shared 2-core machine two OpenMP threads ran ~10x slower than one.
    torch.set_num_threads(max(1, min(2, a.threads)))
    cv2.setNumThreads(1)
    random.seed(a.seed)
    np.random.seed(a.seed)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    os.makedirs(a.out, exist_ok=True)
    model = GateNet()
    opt = torch.optim.AdamW(model.parameters(), lr=a.lr, weight_decay=1e-4)
    start = 0
    if a.resume:
        ck = torch.load(a.resume)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["opt"])
        start = ck["iter"]
    vimgs, vlabels = load_split(a.data, "val", a.val_limit)
    if a.export_only:
        print(json.dumps(evaluate(model, vimgs, vlabels)))
        print("export check, max |opencv - torch|:", export_onnx(model, a.export, vimgs))
        return
    imgs, labels = load_split(a.data, "train", a.train_limit)
    params = sum(p.numel() for p in model.parameters())
    print(f"GateNet: {params} parameters, input {IN_W}x{IN_H}, {len(imgs)} train / {len(vimgs)} val images, "
          f"{a.iters} iterations of {a.batch}, {torch.get_num_threads()} threads", flush=True)
    log = open(os.path.join(a.out, "train_log.jsonl"), "a")
    gen = batches(imgs, labels, a.batch, rng)
    t0 = time.time()
    avg = {}
    warm = 200
    for it in range(start, a.iters):
        progress = it / a.iters
        if a.budget_min > 0:
            progress = max(progress, (time.time() - t0) / (60.0 * a.budget_min))
            if progress >= 1.0:
                print(f"\ntime budget of {a.budget_min} min reached at iteration {it}", flush=True)
                break
        lr = a.lr * min(1.0, (it + 1) / warm) * 0.5 * (1 + math.cos(math.pi * progress))
        for g in opt.param_groups:
            g["lr"] = lr
        x, labs = next(gen)
        tgt, pos = build_targets(labs, band)
        loss, parts = loss_fn(model, model.raw(x), tgt, pos, a.neg_weight)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
        opt.step()
        for k, v in parts.items():
            avg[k] = 0.98 * avg.get(k, v) + 0.02 * v
        done = it + 1 - start
        el = time.time() - t0
        if done % 10 == 0 or it + 1 == a.iters:
            rate = done / el
            eta = (a.iters - it - 1) / max(rate, 1e-9)
            bar = "#" * int(30 * (it + 1) / a.iters)
            sys.stderr.write(f"\r[{bar:<30}] {it + 1}/{a.iters} " + " ".join(f"{k} {v:.3f}" for k, v in avg.items()) +
                             f" lr {lr:.2e} {rate * a.batch:.0f} img/s eta {eta / 60:.1f} min   ")
        last = it + 1 == a.iters or (a.budget_min > 0 and time.time() - t0 >= 60.0 * a.budget_min)
        if (it + 1) % a.val_every == 0 or last:
            m = evaluate(model, vimgs, vlabels)
            m.update({"iter": it + 1, "elapsed_s": round(time.time() - t0, 1), **{k: round(v, 4) for k, v in avg.items()}})
            sys.stderr.write("\n")
            print("val:", json.dumps(m), flush=True)
            log.write(json.dumps(m) + "\n")
            log.flush()
            torch.save({"model": model.state_dict(), "opt": opt.state_dict(), "iter": it + 1},
                       os.path.join(a.out, "ckpt_last.pt"))
    m = evaluate(model, vimgs, vlabels)
    print("final val:", json.dumps(m), flush=True)
    torch.save({"model": model.state_dict(), "opt": opt.state_dict(), "iter": it + 1},
               os.path.join(a.out, "ckpt_last.pt"))
    print(f"trained {it + 1 - start} iterations in {(time.time() - t0) / 60:.1f} min", flush=True)
    if a.export:
        print("export check, max |opencv - torch|:", export_onnx(model, a.export, vimgs), flush=True)


if __name__ == "__main__":
    main()
