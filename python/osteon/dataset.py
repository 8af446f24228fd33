"""Motion corpora to training arrays: a Zarr store of one group per skeleton and a
Parquet manifest, built on this machine's cores or on a Dask cluster.

    summary = osteon.dataset.build(["cmu/", "lafan/*.bvh"], "corpus.zarr", fps=30,
                                   features="rot6d,positions,contacts,root",
                                   window=64, stride=32)
    summary = osteon.dataset.build(inputs, "corpus.zarr", client=dask_client)
    data = osteon.dataset.open("corpus.zarr")
    data.manifest                      # pandas DataFrame: file, hash, group, clip, status, error, line, ...
    g = data.groups[data.group_ids[0]] # one skeleton: g.joints, g.parents, g.files, g.offsets
    g["rot6d"]                         # zarr array (F, J, 6), read lazily
    g.clip(0, "quaternions")           # numpy (frames, J, 4) of clip 0
    mean, std = g.stats("positions_local")
    for batch in data.batches(batch_size=32, seed=0):  # dicts of (B, window, ...) arrays
        ...

The arrays (names fixed, so that any tool can read the store): `offsets` (int64,
clips + 1), `quaternions` (F, J, 4; x y z w, hemisphere-continuous), `rot6d` (F, J, 6:
the rotation matrix's first column, then its second), `axis_angle` (F, J, 3),
`matrices` (F, J, 3, 3), `positions_world` and `positions_local` (F, J, 3; local:
root-relative on the floor, heading removed), `velocities` (F, J, 3), `root` (F, 4:
floor x, z, cos and sin of the heading), `contacts` (F, 2: left, right foot), and
`windows` (start frames) when windows were asked. Reading needs zarr (and pyarrow for
the manifest); building on a cluster needs distributed.
"""

import json
import os
import sys

import numpy as np

from ._osteon import _dataset as _core

Planner = _core.Planner


def options(features=None, fps=None, scale=None, units=None, window=None, stride=None,
            chunk_frames=4096, positions="replace", lenient=False):
    """The build options as the store records them (JSON text), checked."""
    if isinstance(features, (list, tuple)):
        features = ",".join(features)
    return _core._dataset_options(features, fps, scale, units, window, stride,
                                  chunk_frames, positions, lenient)


def files(inputs):
    """The files of folders, glob patterns and files, in the order a build takes them."""
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    return _core._dataset_expand([os.fspath(p) for p in inputs])


# Module functions, so that Dask pickles them by name.
def _scan(paths, opts, known):
    return _core._dataset_scan(paths, opts, known)


def _write(task, out, opts):
    return _core._dataset_write_task(out, opts, task)


def build(inputs, out, *, features=None, fps=None, scale=None, units=None, window=None,
          stride=None, chunk_frames=4096, positions="replace", lenient=False,
          client=None, chunks_per_task=None, progress=None, _midway=None):
    """Builds the store `out` from `inputs` (folders, glob patterns, files), or adds
    to the one there (files whose content hash is stored are skipped). Returns the
    summary: files, clips, failed, skipped, known, frames, bytes, groups.

    `client`: None runs on this machine's cores in the core (one pass, chunks written
    as they fill). A `distributed.Client` (or a scheduler's address) runs two rounds
    of tasks: the workers scan runs of files (hash, parse: skeleton and frames), the
    plan is made here in file order, then each task recomputes the clips of a range
    of chunks (`chunks_per_task`; default about four tasks a worker) from their files
    and writes it. Nothing but file names and plans travels, every task can be run
    again (chunks are written whole, by renaming), so a worker lost midway costs only
    its tasks; the store is the same bytes as without a client."""
    paths = files(inputs)
    opts = options(features, fps, scale, units, window, stride, chunk_frames,
                   positions, lenient)
    out = os.fspath(out)
    if client is None:
        return _core._dataset_build(paths, out, opts, progress)
    own = None
    if isinstance(client, str):
        from distributed import Client
        client = own = Client(client)
    try:
        return _build_on(client, paths, out, opts, chunks_per_task, progress, _midway)
    finally:
        if own is not None:
            own.close()


def _build_on(client, paths, out, opts, chunks_per_task, progress, midway):
    from distributed import as_completed

    planner = Planner(out, opts)
    known = set(planner.known())
    workers = max(1, len(client.scheduler_info()["workers"]))
    per_run = max(1, min(64, len(paths) // (4 * workers)))
    runs = [paths[i:i + per_run] for i in range(0, len(paths), per_run)]
    scans = client.map(_scan, runs, opts=opts, known=known, pure=False, retries=3)
    done = 0
    for run, scan in zip(runs, scans):
        for result in scan.result():
            planner.add(result)
        done += len(run)
        if progress is not None:
            progress(done, len(paths), 0, 0)
    del scans
    if chunks_per_task is None:
        chunks_per_task = max(1, -(-planner.chunks() // (2 * workers)))
    tasks = planner.write_tasks(chunks_per_task)
    futures = client.map(_write, tasks, out=out, opts=opts, pure=False, retries=3)
    index = {f.key: i for i, f in enumerate(futures)}
    first = True
    for f in as_completed(futures):
        planner.set_moments(tasks[index[f.key]], f.result())
        if first and midway is not None:
            midway()
        first = False
    return planner.finish()


def _main_from_cli(job_text):
    """`osteon dataset --scheduler processes|ADDRESS`: the command line hands over the
    expanded files and its options as JSON."""
    job = json.loads(job_text)
    from distributed import Client, LocalCluster

    scheduler = job["scheduler"]
    o = job["options"]
    opts = json.dumps(o)
    if scheduler == "processes":
        cluster = LocalCluster(processes=True)
        client = Client(cluster)
    else:
        cluster, client = None, Client(scheduler)
    try:
        s = _build_on(client, job["files"], job["output"], opts, None, None, None)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    print(f"{job['output']}: {s['files']} file(s), {s['bytes'] / 1e6:.1f} MB: "
          f"{s['clips']} clip(s), {s['frames']} frames in {s['groups']} group(s); "
          f"{s['failed']} failed, {s['skipped']} skipped (repeated content), "
          f"{s['known']} already stored")
    m = Dataset(job["output"]).manifest
    for r in m[m.status == "failed"].itertuples():
        where = f":{int(r.line)}:{int(r.column)}" if r.line == r.line else ""  # NaN: no line
        print(f"{r.file}{where}: {r.error}", file=sys.stderr)
    return 0 if (m.status == "ok").any() else 1


class Group:
    """One skeleton's clips: attributes and arrays of `groups/<id>`."""

    def __init__(self, zgroup, gid):
        self._g = zgroup
        self.id = gid
        a = dict(zgroup.attrs)
        self.joints = list(a["joints"])
        self.parents = np.array(a["parents"], dtype=np.int32)
        self.files = list(a["files"])
        self.animations = list(a.get("animations", [None] * len(self.files)))
        self.fps = np.array(a["fps"], dtype=np.float64)
        self.rest_offsets = np.array(a["offsets"], dtype=np.float32).reshape(-1, 3)
        self.offsets = np.asarray(zgroup["offsets"][:], dtype=np.int64)

    @property
    def features(self):
        return [k for k in ("quaternions", "rot6d", "axis_angle", "matrices",
                            "positions_world", "positions_local", "velocities", "root",
                            "contacts") if k in self._g]

    def __len__(self):
        return len(self.files)

    def __getitem__(self, name):
        """The zarr array `name` (read lazily)."""
        return self._g[name]

    def clip(self, c, feature):
        """Clip `c`'s rows of `feature`, as numpy."""
        return self._g[feature][int(self.offsets[c]):int(self.offsets[c + 1])]

    def stats(self, feature):
        """(mean, std) of `feature` over every frame of the group (float64)."""
        s = self._g["stats"][feature]
        return np.asarray(s["mean"][:]), np.asarray(s["std"][:])

    @property
    def windows(self):
        """Start frames of the windows (int64), or None when none were asked."""
        return np.asarray(self._g["windows"][:]) if "windows" in self._g else None

    @property
    def window(self):
        return int(self._g["windows"].attrs["window"]) if "windows" in self._g else None

    def __repr__(self):
        return (f"<osteon.dataset.Group {self.id}: {len(self.joints)} joints, "
                f"{len(self.files)} clips, {int(self.offsets[-1])} frames>")


class Dataset:
    """A store built by `build`, opened for reading (`open`)."""

    def __init__(self, path):
        import zarr

        self.path = os.fspath(path)
        self._root = zarr.open_group(self.path, mode="r")
        self.options = dict(self._root.attrs["options"])
        self.group_ids = list(self._root.attrs["groups"])
        self.groups = {g: Group(self._root["groups"][g], g) for g in self.group_ids}

    @property
    def manifest(self):
        """The manifest, a pandas DataFrame (a pyarrow Table without pandas)."""
        import pyarrow.parquet as pq

        t = pq.read_table(os.path.join(self.path, "manifest.parquet"))
        try:
            return t.to_pandas()
        except ImportError:
            return t

    def batches(self, batch_size=32, group=None, features=None, seed=0, shuffle=True,
                normalize=False, drop_last=False):
        """Batches of windows (the store's `windows`, or pass window= to `build`): dicts
        of feature -> (B, window, ...) numpy arrays, plus "start" (B,) and "clip" (B,).
        `normalize`: each feature minus its mean over its standard deviation (float
        features; zero spreads left at 1)."""
        g = self.groups[group if group is not None else self.group_ids[0]]
        if g.windows is None:
            raise ValueError("the store has no windows: build it with window=")
        names = features or [f for f in g.features if f != "contacts"] + (
            ["contacts"] if "contacts" in g.features else [])
        data = {f: np.asarray(g[f][:]) for f in names}
        stats = {f: g.stats(f) for f in names if normalize and f != "contacts"}
        starts = g.windows
        order = np.random.default_rng(seed).permutation(len(starts)) if shuffle else \
            np.arange(len(starts))
        w = g.window
        idx = np.arange(w)
        for b in range(0, len(order), batch_size):
            pick = starts[order[b:b + batch_size]]
            if drop_last and len(pick) < batch_size:
                break
            rows = pick[:, None] + idx[None, :]
            out = {}
            for f in names:
                x = data[f][rows]
                if f in stats:
                    mean, std = stats[f]
                    x = ((x - mean) / np.where(std > 0, std, 1.0)).astype(np.float32)
                out[f] = x
            out["start"] = pick
            out["clip"] = np.searchsorted(g.offsets, pick, side="right") - 1
            yield out

    def torch_dataset(self, group=None, features=None, normalize=False):
        """A `torch.utils.data.Dataset` of the windows (needs torch)."""
        import torch

        parent = self
        g = self.groups[group if group is not None else self.group_ids[0]]
        names = features or g.features
        data = {f: np.asarray(g[f][:]) for f in names}
        stats = {f: g.stats(f) for f in names if normalize and f != "contacts"}
        starts, w = g.windows, g.window

        class Windows(torch.utils.data.Dataset):
            dataset = parent

            def __len__(self):
                return len(starts)

            def __getitem__(self, i):
                s = int(starts[i])
                item = {}
                for f in names:
                    x = data[f][s:s + w]
                    if f in stats:
                        x = (x - stats[f][0]) / np.where(stats[f][1] > 0, stats[f][1], 1.0)
                    item[f] = torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32))
                return item

        return Windows()


def open(path):  # noqa: A001 (the name the issue gives; builtins.open is not used here)
    """Opens a store built by `build` for reading."""
    return Dataset(path)
