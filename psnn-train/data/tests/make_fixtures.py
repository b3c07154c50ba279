#!/usr/bin/env python3
"""Write the small NeuTouch-layout fixtures the loader tests read (psnn-train/data/tests/fixtures/).

Run once by hand (needs numpy and torch; CI only reads the committed files):
    python3 psnn-train/data/tests/make_fixtures.py

Every dataset holds N = 10 samples (2 classes x 5, numbered class by class), 78 taxels x 2
polarities x T = 6 steps, with the known pattern
    x[n, taxel, pol, t] = 1 if (7n + 3 taxel + 5 pol + 11 t) % 13 == 0 else 0
which the Rust tests recompute. Splits are fold 1: per class, the last sample is the test sample.
"""
import os
import numpy as np
import torch

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fixtures")
N, TAXELS, POL, T, PER_CLASS = 10, 78, 2, 6, 5


def pattern(n=N, t=T):
    i = np.arange(n)[:, None, None, None]
    k = np.arange(TAXELS)[None, :, None, None]
    p = np.arange(POL)[None, None, :, None]
    s = np.arange(t)[None, None, None, :]
    return ((7 * i + 3 * k + 5 * p + 11 * s) % 13 == 0).astype(np.float32)


def splits(folder):
    test = [c * PER_CLASS + PER_CLASS - 1 for c in range(N // PER_CLASS)]
    train = [i for i in range(N) if i not in test]
    for name, idx in (("train", train), ("test", test)):
        with open(os.path.join(folder, f"{name}_80_20_1.txt"), "w") as f:
            for i in idx:
                f.write(f"{i}\t{i // PER_CLASS}\n")


def folder(name):
    d = os.path.join(HERE, name)
    os.makedirs(d, exist_ok=True)
    return d


def main():
    x = pattern()
    # tact.pt, zip format (torch >= 1.6 default).
    d = folder("pt_zip")
    torch.save(torch.from_numpy(x), os.path.join(d, "tact.pt"))
    splits(d)
    # tact.pt, legacy pickle format (what torch 1.4, pinned by VT-SNN, wrote).
    d = folder("pt_legacy")
    torch.save(torch.from_numpy(x), os.path.join(d, "tact.pt"), _use_new_zipfile_serialization=False)
    splits(d)
    # A non-contiguous tensor (saved with its strides): [N, T, 2, 78] permuted to [N, 78, 2, T].
    d = folder("pt_strided")
    y = torch.from_numpy(np.ascontiguousarray(x.transpose(0, 3, 2, 1))).permute(0, 3, 2, 1)
    assert not y.is_contiguous()
    torch.save(y, os.path.join(d, "tact.pt"))
    splits(d)
    # Per-sample uint8 .npy files.
    d = folder("npy")
    for i in range(N):
        np.save(os.path.join(d, f"{i}_tact.npy"), x[i].astype(np.uint8))
    splits(d)
    # Bad inputs (one file each; those rejected before the splits are read are 1-sample tiny).
    d = folder("bad")
    torch.save(torch.from_numpy(x[:1].astype(np.float64)), os.path.join(d, "float64.pt"))
    nb = x.copy()
    nb[3, 10, 1, 2] = 0.5
    torch.save(torch.from_numpy(nb), os.path.join(d, "nonbinary.pt"))
    torch.save(torch.from_numpy(x[:1]).reshape(1, 156, T), os.path.join(d, "shape.pt"))
    torch.save({"tact": torch.from_numpy(x[:1])}, os.path.join(d, "dict.pt"))
    np.save(os.path.join(d, "float64.npy"), x[0].astype(np.float64))
    np.save(os.path.join(d, "shape.npy"), np.zeros((78, 3, T), dtype=np.uint8))
    v = x[0].astype(np.uint8)
    v[5, 0, 1] = 2
    np.save(os.path.join(d, "nonbinary.npy"), v)


if __name__ == "__main__":
    main()
