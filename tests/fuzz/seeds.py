"""Valid seed files of every format, written by quatkit itself."""

from __future__ import annotations

import os

import numpy as np

# format name -> (file name, CLI command)
POINT_EXT = ("npy", "npz", "csv", "xyz", "txt", "ply", "las", "laz")
CLIP_EXT = ("json", "csv", "npz", "bvh", "gltf", "glb")


def _pointcloud(folder: str) -> list[tuple[str, str]]:
    import quatkit.pointcloud as pc

    rng = np.random.default_rng(1)
    pts = rng.normal(size=(40, 3))
    nrm = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    out = []

    def add(name):
        out.append((os.path.join(folder, name), "rotate"))

    np.save(os.path.join(folder, "pts.npy"), pts)
    add("pts.npy")
    np.save(os.path.join(folder, "pts32.npy"), pts.astype(np.float32))
    add("pts32.npy")
    rec = np.zeros(40, [("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("nx", "<f4"), ("ny", "<f4"),
                        ("nz", "<f4"), ("label", "<i4")])  # fmt: skip
    for i, k in enumerate("xyz"):
        rec[k] = pts[:, i]
        rec["n" + k] = nrm[:, i]
    np.save(os.path.join(folder, "rec.npy"), rec)
    add("rec.npy")
    np.savez(os.path.join(folder, "cloud.npz"), points=pts, normals=nrm, label=np.arange(40))
    add("cloud.npz")
    np.savez_compressed(os.path.join(folder, "packed.npz"), points=pts.astype(np.float32))
    add("packed.npz")
    with open(os.path.join(folder, "cloud.csv"), "w") as f:
        f.write("x,y,z,nx,ny,nz,label\n")
        for p, n, i in zip(pts, nrm, range(40)):
            f.write(",".join(f"{v:.17g}" for v in (*p, *n)) + f",{i}\n")
    add("cloud.csv")
    with open(os.path.join(folder, "cloud.xyz"), "w") as f:
        f.write("# a comment\n")
        for p in pts:
            f.write(" ".join(f"{v:.9g}" for v in p) + "\n")
    add("cloud.xyz")
    np.savetxt(os.path.join(folder, "cloud.txt"), pts)
    add("cloud.txt")
    for enc in ("ascii", "binary_little_endian", "binary_big_endian"):
        name = f"torus_{enc}.ply"
        pc.make_sample(os.path.join(folder, name), n=30, seed=2, encoding=enc)
        add(name)
    try:
        import laspy
    except ImportError:
        return out
    hdr = laspy.LasHeader(point_format=3, version="1.2")
    hdr.offsets = [0.0, 0.0, 0.0]
    hdr.scales = [0.001, 0.001, 0.001]
    las = laspy.LasData(hdr)
    las.x, las.y, las.z = pts[:, 0], pts[:, 1], pts[:, 2]
    las.intensity = np.arange(40, dtype=np.uint16)
    las.write(os.path.join(folder, "cloud.las"))
    add("cloud.las")
    try:
        las.write(os.path.join(folder, "cloud.laz"))
        add("cloud.laz")
    except Exception:  # no LAZ backend
        pass
    return out


def _clips(folder: str) -> list[tuple[str, str]]:
    import quatkit as qk
    import quatkit.animation as an

    t = np.array([0.0, 0.25, 0.5, 1.0])
    q = qk.random(4, rng=3)
    clip = an.Clip(
        [an.Track("root", t, q, method="squad"), an.Track("arm", t[:3], q[:3], method="slerp")],
        translations=[an.TranslationTrack("root", t, np.arange(12.0).reshape(4, 3))],
    )
    out = []
    for ext in ("json", "csv", "npz"):
        p = os.path.join(folder, f"clip.{ext}")
        an.save(p, clip)
        out.append((p, "bake"))
    linear = an.Clip([an.Track(tr.name, tr.times, tr.keys, method="slerp") for tr in clip.tracks],
                     translations=clip.translations)  # fmt: skip
    for ext in ("gltf", "glb"):
        p = os.path.join(folder, f"clip.{ext}")
        an.save(p, linear)
        out.append((p, "bake"))
    p = os.path.join(folder, "clip.bvh")
    an.save(p, an.bake_clip(clip, 8.0), fps=8.0)
    out.append((p, "bake"))
    return out


def derived(folder: str, seeds: list[tuple[str, str]]) -> list[tuple[str, str]]:
    """Files quatkit's writers produce from the seeds (rotate and bake outputs)."""
    from quatkit.cli import main

    out = []
    jobs = [
        ("rotate", "pts.npy", "out_from_npy.ply", ["--ply-format", "binary_little_endian"]),
        ("rotate", "rec.npy", "out_rec.npy", []),
        ("rotate", "cloud.npz", "out_cloud.npz", []),
        ("rotate", "cloud.csv", "out_cloud.csv", []),
        ("rotate", "torus_ascii.ply", "out_torus.ply", ["--ply-format", "binary_big_endian"]),
        ("rotate", "pts.npy", "out_pts.xyz", []),
        ("bake", "clip.json", "out_baked.json", []),
        ("bake", "clip.json", "out_baked.bvh", []),
        ("bake", "clip.json", "out_baked.glb", []),
        ("bake", "clip.gltf", "out_baked.gltf", []),
        ("bake", "clip.npz", "out_baked.npz", []),
        ("bake", "clip.json", "out_baked.csv", []),
    ]
    have = {os.path.basename(p) for p, _ in seeds}
    import contextlib
    import io

    for cmd, src, dst, extra in jobs:
        if src not in have:
            continue
        d = os.path.join(folder, dst)
        argv = [cmd, os.path.join(folder, src), "-o", d, *extra]
        argv += ["--axis-angle", "0,0,1,30", "--degrees"] if cmd == "rotate" else ["--fps", "10"]
        with contextlib.redirect_stdout(io.StringIO()):
            rc = main(argv)
        if rc == 0 and os.path.exists(d):
            out.append((d, cmd))
    return out


def make_seeds(folder: str, real: list[str] = ()) -> list[tuple[str, str]]:
    """Write the seed files into ``folder``; returns ``[(path, command)]``."""
    os.makedirs(folder, exist_ok=True)
    seeds = _pointcloud(folder) + _clips(folder)
    seeds += derived(folder, seeds)
    for path in real:
        ext = os.path.splitext(path)[1].lower()
        seeds.append((path, "bake" if ext in (".bvh", ".json", ".gltf", ".glb") else "rotate"))
    return seeds
