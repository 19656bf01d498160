"""State serialisation of LWPR: canonical bytes, pickling support and the .npz file format.

File format (version 4): an uncompressed NumPy ``.npz`` archive (portable: little-endian
float64/int64 arrays, no pickled objects) with the members

``kind``            "motorlearn.lwpr.LWPR"
``format_version``  int64 scalar, currently 4 (versions 1-3 are read too)
``n_in``, ``n_out`` int64 scalars
``hp``              float64 hyper-parameter array (layout in ``_layout``)
``f{o}``            float64 RF fields of output o, field-major with capacity = n_rfs[o]
``i{o}``            int64 header (n_rfs, n_pruned, n_data, cap) + projections per RF
``sha256``          hex digest of :func:`state_bytes` of the stored state

Loading checks the kind, the version, every shape, and the checksum, and raises
:class:`LWPRFormatError` (a ``ValueError``) for any truncated, corrupted, foreign or
wrong-version file. Writing is atomic (:func:`motorlearn.outputs.atomic_write`): a temporary
file in the target directory, fsync, then ``os.replace``; only a regular file is replaced.
"""

from __future__ import annotations

import hashlib
import io
import os
import zipfile
from typing import Any

import numpy as np

from motorlearn.outputs import atomic_write

from . import _layout as lay
from . import parameters as prm

FORMAT_KIND = "motorlearn.lwpr.LWPR"
FORMAT_VERSION = 4
# Version 1 had no collapse_ratio (slot HP_COLLAPSE_RATIO of hp). Its files are read and
# given collapse_ratio = 0, the behaviour they were written with, so that further updates
# continue exactly as before. Versions 1 and 2 had no rules and robust (slots HP_RULES,
# HP_ROBUST): they were written under this library's rules without the robust update, and
# are given rules = "motorlearn", robust = 0. (With format 3 this library's rules changed
# where they adapt D or prune: its step limit, pruning and 1/(1-h) rules are now the
# reference's; further updates of an older file follow those. Its predictions, and updates
# with update_D off and w_prune = 1, are unchanged.) Versions 1-3 had no
# forget_by_activation (slot HP_FORGET_BY_ACTIVATION): they are given 0, the reference's
# forgetting, likewise.
READABLE_VERSIONS = (1, 2, 3, 4)
# length of hp in a file of each version, less the current hp_size
_HP_SHORTER = {1: 4, 2: 3, 3: 1, 4: 0}


class LWPRFormatError(ValueError):
    """A file or state that is not a valid serialised LWPR model."""


def compact_arrays(fbuf: np.ndarray, ibuf: np.ndarray, n_in: int) -> tuple[list, list]:
    """Per output the RF fields, field after field, each (n_rfs, size) row-major, and the
    ints with capacity = n_rfs: the canonical form, independent of the in-memory layout."""
    fl, il = [], []
    for o in range(fbuf.shape[0]):
        cap = int(ibuf[o, lay.I_CAP])
        K = int(ibuf[o, lay.I_NRFS])
        parts = [lay.field_view(fbuf[o], f, n_in, cap)[:K].ravel() for f in range(lay.N_FIELDS)]
        fl.append(np.concatenate(parts))
        ints = ibuf[o, : lay.I_HEADER + K].copy()
        ints[lay.I_CAP] = K
        il.append(ints)
    return fl, il


def expand_arrays(fl: list, il: list, n_in: int, cap: int) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`compact_arrays` into buffers of capacity ``cap``."""
    offs = lay.rf_offsets(n_in)
    n_out = len(fl)
    fbuf = np.zeros((n_out, int(lay.row_length(n_in, cap))))
    ibuf = np.zeros((n_out, lay.I_HEADER + cap), dtype=np.int64)
    for o in range(n_out):
        K = int(il[o][lay.I_NRFS])
        pos = 0
        for f in range(lay.N_FIELDS):
            size = int(offs[f + 1] - offs[f])
            lay.field_view(fbuf[o], f, n_in, cap)[:K] = fl[o][pos : pos + K * size].reshape(K, size)
            pos += K * size
        ibuf[o, : lay.I_HEADER + K] = il[o]
        ibuf[o, lay.I_CAP] = cap
    return fbuf, ibuf


def state_bytes_from(n_in: int, n_out: int, hp: np.ndarray, fl: list, il: list,
                     version: int = FORMAT_VERSION) -> bytes:  # fmt: skip
    """Canonical byte string of a state given in compact form (``hp`` in the layout of
    ``version``)."""
    h = io.BytesIO()
    h.write(FORMAT_KIND.encode())
    h.write(np.array([version, n_in, n_out], dtype="<i8").tobytes())
    h.write(np.ascontiguousarray(hp, dtype="<f8").tobytes())
    for f, i in zip(fl, il, strict=True):
        h.write(np.ascontiguousarray(i, dtype="<i8").tobytes())
        h.write(np.ascontiguousarray(f, dtype="<f8").tobytes())
    return h.getvalue()


def validate_content(n_in: int, n_out: int, hp: np.ndarray, fl: list, il: list) -> None:
    """The stored values are a state the constructor and the kernels could have produced:
    hyper-parameters in range (same rules as the constructor), finite RF data, valid counts.
    Raises ValueError naming the offending value."""
    if hp[lay.HP_N_IN] != n_in or hp[lay.HP_N_OUT] != n_out:
        raise ValueError(f"hp holds n_in={hp[lay.HP_N_IN]}, n_out={hp[lay.HP_N_OUT]}")
    prm.check_real("w_gen", hp[lay.HP_W_GEN], low=0.0, high=1.0, low_open=False)
    prm.check_real("w_prune", hp[lay.HP_W_PRUNE], low=0.0, high=1.0)
    prm.check_real("penalty", hp[lay.HP_PENALTY], low=0.0, low_open=False)
    for idx, name in ((lay.HP_INIT_LAMBDA, "init_lambda"), (lay.HP_FINAL_LAMBDA, "final_lambda"),
                      (lay.HP_TAU_LAMBDA, "tau_lambda")):  # fmt: skip
        prm.check_real(name, hp[idx], low=0.0, high=1.0)
    prm.check_real("init_S2", hp[lay.HP_INIT_S2], low=0.0)
    prm.check_real("add_threshold", hp[lay.HP_ADD_THRESHOLD], low=0.0)
    prm.check_real("meta_rate", hp[lay.HP_META_RATE], low=0.0)
    prm.check_real("update cutoff", hp[lay.HP_UPDATE_CUTOFF], low=0.0, high=1.0)
    prm.check_real("collapse_ratio", hp[lay.HP_COLLAPSE_RATIO], low=0.0, high=1.0, low_open=False,
                   high_open=True)  # fmt: skip
    prm.check_real("robust", hp[lay.HP_ROBUST], low=0.0, low_open=False)
    for idx, name in ((lay.HP_META, "meta"), (lay.HP_UPDATE_D, "update_D"),
                      (lay.HP_DIAG_ONLY, "diag_only"), (lay.HP_KERNEL, "kernel"),
                      (lay.HP_RULES, "rules"),
                      (lay.HP_FORGET_BY_ACTIVATION, "forget_by_activation")):  # fmt: skip
        if hp[idx] not in (0.0, 1.0):
            raise ValueError(f"{name} code must be 0 or 1, got {hp[idx]!r}")
    sl = lay.hp_slices(n_in, n_out)
    prm.check_positive_vector("norm_in", hp[sl["norm_in"]], n_in)
    prm.check_positive_vector("norm_out", hp[sl["norm_out"]], n_out)
    D = hp[sl["init_D"]].reshape(n_in, n_in)
    _, M = prm.check_init_D(D, n_in, bool(hp[lay.HP_DIAG_ONLY]))
    if not np.allclose(M, hp[sl["init_M"]].reshape(n_in, n_in), rtol=1e-10, atol=0.0):
        raise ValueError("init_M is not the Cholesky factor of init_D")
    prm.check_init_alpha(hp[sl["init_alpha"]].reshape(n_in, n_in), n_in)
    for o, (f, i) in enumerate(zip(fl, il, strict=True)):
        if not np.all(np.isfinite(f)):
            raise ValueError(f"output {o}: receptive-field data contain NaN or Inf")
        if i[lay.I_NPRUNED] < 0 or i[lay.I_NDATA] < 0:
            raise ValueError(f"output {o}: negative counts {i[:lay.I_HEADER].tolist()}")


def to_state_dict(n_in: int, n_out: int, hp: np.ndarray, fbuf: np.ndarray,
                  ibuf: np.ndarray) -> dict[str, Any]:  # fmt: skip
    """The arrays of the file format (also the pickle state)."""
    fl, il = compact_arrays(fbuf, ibuf, n_in)
    digest = hashlib.sha256(state_bytes_from(n_in, n_out, hp, fl, il)).hexdigest()
    d: dict[str, Any] = {
        "kind": np.array(FORMAT_KIND),
        "format_version": np.array(FORMAT_VERSION, dtype=np.int64),
        "n_in": np.array(n_in, dtype=np.int64),
        "n_out": np.array(n_out, dtype=np.int64),
        "hp": np.array(hp, dtype=np.float64),
        "sha256": np.array(digest),
    }
    for o in range(n_out):
        d[f"f{o}"] = fl[o]
        d[f"i{o}"] = il[o]
    return d


def from_state_dict(d: Any, source: str = "state") -> tuple[int, int, np.ndarray, list, list]:
    """Validate a state dict (or NpzFile) → (n_in, n_out, hp, fl, il). Raises LWPRFormatError."""
    try:
        kind = str(np.asarray(d["kind"]))
        if kind != FORMAT_KIND:
            raise LWPRFormatError(f"{source}: not an LWPR model file (kind {kind!r})")
        version = int(np.asarray(d["format_version"]))
        if version not in READABLE_VERSIONS:
            raise LWPRFormatError(
                f"{source}: unsupported format_version {version} (this library reads "
                f"versions {', '.join(map(str, READABLE_VERSIONS))})"
            )
        n_in = int(np.asarray(d["n_in"]))
        n_out = int(np.asarray(d["n_out"]))
        if n_in < 1 or n_out < 1:
            raise LWPRFormatError(f"{source}: invalid n_in={n_in} / n_out={n_out}")
        hp = np.asarray(d["hp"], dtype=np.float64).copy()
        if hp.shape != (lay.hp_size(n_in, n_out) - _HP_SHORTER[version],):
            raise LWPRFormatError(f"{source}: hyper-parameter array has shape {hp.shape}")
        offs = lay.rf_offsets(n_in)
        total = int(offs[-1])
        fl, il = [], []
        for o in range(n_out):
            i = np.asarray(d[f"i{o}"])
            f = np.asarray(d[f"f{o}"])
            if i.dtype != np.int64 or f.dtype != np.float64 or i.ndim != 1 or f.ndim != 1:
                raise LWPRFormatError(f"{source}: output {o} arrays have wrong type")
            if i.shape[0] < lay.I_HEADER:
                raise LWPRFormatError(f"{source}: output {o} header truncated")
            K = int(i[lay.I_NRFS])
            if K < 0 or i.shape[0] != lay.I_HEADER + K or int(i[lay.I_CAP]) != K:
                raise LWPRFormatError(f"{source}: output {o} has inconsistent RF count")
            if f.shape[0] != K * total:
                raise LWPRFormatError(f"{source}: output {o} RF data has wrong length")
            if np.any(i[lay.I_HEADER:] < 1) or np.any(i[lay.I_HEADER:] > n_in):
                raise LWPRFormatError(f"{source}: output {o} has invalid projection counts")
            fl.append(f.copy())
            il.append(i.copy())
        digest = str(np.asarray(d["sha256"]))
    except LWPRFormatError:
        raise
    except Exception as exc:  # missing members, unreadable/corrupt zip members, ...
        raise LWPRFormatError(f"{source}: corrupted or truncated LWPR file ({exc})") from exc
    actual = hashlib.sha256(state_bytes_from(n_in, n_out, hp, fl, il, version)).hexdigest()
    if actual != digest:
        raise LWPRFormatError(f"{source}: checksum mismatch, the file is corrupted")
    if version == 1:
        hp = np.insert(hp, lay.HP_COLLAPSE_RATIO, 0.0)
    if version <= 2:
        hp = np.insert(hp, lay.HP_RULES, [0.0, 0.0])  # rules = motorlearn, robust = 0
    if version <= 3:
        hp = np.insert(hp, lay.HP_FORGET_BY_ACTIVATION, 0.0)
    try:
        validate_content(n_in, n_out, hp, fl, il)
    except ValueError as exc:
        raise LWPRFormatError(f"{source}: invalid LWPR model content: {exc}") from exc
    return n_in, n_out, hp, fl, il


def save_npz(path: str | os.PathLike, arrays: dict[str, Any]) -> None:
    """Write ``arrays`` to ``path`` atomically, a regular file only: a new name, an existing
    file, or the file a symbolic link leads to (the link is kept); a directory, device, FIFO or
    socket, which an ``os.replace`` would destroy, is refused with
    :class:`~motorlearn.errors.OutputPathError` (a ``ValueError``). See
    :func:`motorlearn.outputs.atomic_write`."""

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    atomic_write(path, write, option="path", writer="LWPR.save")


def load_npz(path: str | os.PathLike) -> tuple[int, int, np.ndarray, list, list]:
    """Read and validate a model file; LWPRFormatError if it is not a valid one."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError:
        raise
    try:
        npz = np.load(io.BytesIO(data), allow_pickle=False)
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise LWPRFormatError(f"{path}: not a readable LWPR file ({exc})") from exc
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise LWPRFormatError(f"{path}: not an LWPR file (a plain .npy array)")
    with npz:
        return from_state_dict(npz, source=path)
