"""The model files of the reference library (lwpr 1.2.6): its XML and its binary format.

Both hold the same content (lwpr_xml.c, lwpr_binio.c of the reference): the model's
hyper-parameters, then per output the RFs with their statistics. Here a file is read into
and written from :class:`RefModel`, an intermediate form in the reference's orientation
(projection j of U, P, SXresYres, SSXres is column j of an (n_in, nReg) matrix), which
:func:`to_state` and :func:`from_state` convert from and to the state of
:class:`motorlearn.lwpr.LWPR`.

XML: values printed with ``%12.6f`` (or ``%12.6e`` when the first entry of a vector or
matrix is below 0.01 or at least 1000 in magnitude), so reading one is lossy by the
reference's own design; this module writes the same text. Binary: little-endian int32 and
float64 in the order of lwpr_write_binary (version tag -1), lossless, as the reference
writes it on x86-64. Statistics this library keeps and the reference does not (the
confidence statistics, see ``_layout``) are derived on reading from the reference's
(sum_e_cv2, sum_w and SSp of the last projection in use); the per-RF and model-level
input variances var_x, which no computation of the reference reads, are written as 0 and
ignored on reading.
"""

from __future__ import annotations

import os
import struct
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _layout as lay
from .io import LWPRFormatError

KERNEL_NAMES = ("Gaussian", "BiSquare")  # the reference's codes 0, 1
BINARY_VERSION = -1  # LWPR_BINIO_VERSION of the reference

# the reference's model-level scalars, in the order of its files
_HP_SCALARS = (
    ("meta_rate", lay.HP_META_RATE), ("penalty", lay.HP_PENALTY), ("w_gen", lay.HP_W_GEN),
    ("w_prune", lay.HP_W_PRUNE), ("init_lambda", lay.HP_INIT_LAMBDA),
    ("final_lambda", lay.HP_FINAL_LAMBDA), ("tau_lambda", lay.HP_TAU_LAMBDA),
    ("init_S2", lay.HP_INIT_S2), ("add_threshold", lay.HP_ADD_THRESHOLD),
)  # fmt: skip
# RF members: name, kind (m = n×n matrix, p = n×nReg matrix, r = nReg vector, i = n_in
# vector, s = scalar, t = int), in the order of the reference's files
_RF_MEMBERS = (
    ("D", "m"), ("M", "m"), ("alpha", "m"), ("beta0", "s"), ("beta", "r"), ("c", "i"),
    ("SXresYres", "p"), ("SSs2", "r"), ("SSYres", "r"), ("SSXres", "p"), ("U", "p"),
    ("P", "p"), ("H", "r"), ("r", "r"), ("h", "m"), ("b", "m"), ("sum_w", "r"),
    ("sum_e_cv2", "r"), ("sum_e2", "s"), ("SSp", "s"), ("n_data", "r"), ("trustworthy", "t"),
    ("lambda", "r"), ("mean_x", "i"), ("var_x", "i"), ("w", "s"), ("s", "r"),
)  # fmt: skip
# RF members that map one to one onto a field of this library (per-projection rows for "p")
_FIELD_OF = {
    "c": lay.F_C, "mean_x": lay.F_MX, "beta": lay.F_BETA, "SSs2": lay.F_SS2,
    "SSYres": lay.F_SSY, "H": lay.F_H, "r": lay.F_RR, "sum_w": lay.F_SW,
    "sum_e_cv2": lay.F_SECV, "n_data": lay.F_ND, "lambda": lay.F_LAM, "s": lay.F_S,
    "beta0": lay.F_BETA0, "sum_e2": lay.F_SE2, "SSp": lay.F_SSP, "trustworthy": lay.F_TRUST,
    "U": lay.F_U, "P": lay.F_P, "SXresYres": lay.F_SXY, "SSXres": lay.F_SSX,
}  # fmt: skip


@dataclass
class RefModel:
    """A model in the reference's terms (normalised units, as the reference stores it)."""

    n_in: int
    n_out: int
    kernel: int = 0
    n_data: int = 0
    mean_x: np.ndarray | None = None
    var_x: np.ndarray | None = None
    ints: dict[str, int] = field(default_factory=dict)  # diag_only, update_D, meta
    scalars: dict[str, float] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)  # init_*, norm_in/out
    n_pruned: list[int] = field(default_factory=list)
    rfs: list[list[dict[str, Any]]] = field(default_factory=list)  # per output


# --------------------------------------------------------------------------- state <-> RefModel


def from_state(n_in: int, n_out: int, hp: np.ndarray, fl: list, il: list) -> RefModel:
    """The reference's view of a state in compact form (``io.compact_arrays``)."""
    n = n_in
    sl = lay.hp_slices(n_in, n_out)
    diag = hp[lay.HP_DIAG_ONLY] != 0.0
    init_alpha = hp[sl["init_alpha"]].reshape(n, n)
    ref = RefModel(n_in, n_out, kernel=int(hp[lay.HP_KERNEL]), n_data=int(il[0][lay.I_NDATA]),
                   mean_x=np.zeros(n), var_x=np.zeros(n))  # fmt: skip
    ref.ints = {"diag_only": int(diag), "update_D": int(hp[lay.HP_UPDATE_D]),
                "meta": int(hp[lay.HP_META])}  # fmt: skip
    ref.scalars = {name: float(hp[idx]) for name, idx in _HP_SCALARS}
    ref.arrays = {"init_alpha": init_alpha.copy(), "norm_in": hp[sl["norm_in"]].copy(),
                  "norm_out": hp[sl["norm_out"]].copy(),
                  "init_D": hp[sl["init_D"]].reshape(n, n).copy(),
                  "init_M": hp[sl["init_M"]].reshape(n, n).copy()}  # fmt: skip
    offs = lay.rf_offsets(n)
    for o in range(n_out):
        K = int(il[o][lay.I_NRFS])
        ref.n_pruned.append(int(il[o][lay.I_NPRUNED]))

        def fld(f: int, k: int) -> np.ndarray:
            size = int(offs[f + 1] - offs[f])
            return fl[o][offs[f] * K + k * size : offs[f] * K + (k + 1) * size]  # noqa: B023

        rfs = []
        for k in range(K):
            R = int(il[o][lay.I_HEADER + k])
            rf: dict[str, Any] = {"nReg": R}
            for name, kind in _RF_MEMBERS:
                if name in _FIELD_OF:
                    v = fld(_FIELD_OF[name], k)
                    if kind == "p":
                        rf[name] = v.reshape(n, n)[:R].T.copy()
                    elif kind == "r":
                        rf[name] = v[:R].copy()
                    elif kind in ("s", "t"):
                        rf[name] = float(v[0]) if kind == "s" else int(v[0])
                    else:
                        rf[name] = v.copy()
            if diag:
                mg = fld(lay.F_MG, k)
                rf["M"] = np.diag(mg)
                rf["D"] = np.diag(mg * mg)
                rf["alpha"] = init_alpha.copy()
                rf["b"] = np.zeros((n, n))
                rf["h"] = np.zeros((n, n))
                for f, name in ((lay.F_ALPHA, "alpha"), (lay.F_B, "b"), (lay.F_HM, "h")):
                    np.fill_diagonal(rf[name], fld(f, k)[:n])
            else:
                for f, name in ((lay.F_M, "M"), (lay.F_D, "D"), (lay.F_ALPHA, "alpha"),
                                (lay.F_B, "b"), (lay.F_HM, "h")):  # fmt: skip
                    rf[name] = fld(f, k).reshape(n, n).copy()
            rf["var_x"] = np.zeros(n)
            rf["w"] = 0.0
            rfs.append(rf)
        ref.rfs.append(rfs)
    return ref


def to_state(ref: RefModel, rules: int = 1) -> tuple[int, int, np.ndarray, list, list]:
    """(n_in, n_out, hp, fl, il) of this library for a model read from a reference file,
    with the given rules code (1: the reference's, so that learning continues as there)."""
    n, n_out = ref.n_in, ref.n_out
    hp = np.zeros(lay.hp_size(n, n_out))
    sl = lay.hp_slices(n, n_out)
    hp[lay.HP_N_IN] = n
    hp[lay.HP_N_OUT] = n_out
    diag = bool(ref.ints["diag_only"])
    hp[lay.HP_DIAG_ONLY] = float(diag)
    hp[lay.HP_UPDATE_D] = float(bool(ref.ints["update_D"]))
    hp[lay.HP_META] = float(bool(ref.ints["meta"]))
    hp[lay.HP_KERNEL] = float(ref.kernel)
    hp[lay.HP_UPDATE_CUTOFF] = 0.001
    hp[lay.HP_RULES] = float(rules)
    for name, idx in _HP_SCALARS:
        hp[idx] = ref.scalars[name]
    for name in ("norm_in", "norm_out"):
        hp[sl[name]] = ref.arrays[name]
    for name in ("init_D", "init_M", "init_alpha"):
        hp[sl[name]] = ref.arrays[name].ravel()
    offs = lay.rf_offsets(n)
    total = int(offs[-1])
    fl, il = [], []
    for o in range(n_out):
        rfs = ref.rfs[o]
        K = len(rfs)
        f = np.zeros(K * total)
        ints = np.zeros(lay.I_HEADER + K, dtype=np.int64)
        ints[lay.I_NRFS] = K
        ints[lay.I_CAP] = K
        ints[lay.I_NPRUNED] = ref.n_pruned[o]
        ints[lay.I_NDATA] = ref.n_data

        def put(fi: int, k: int, v: np.ndarray) -> None:
            size = int(offs[fi + 1] - offs[fi])
            a = np.zeros(size)
            v = np.ravel(v)
            a[: v.size] = v
            f[offs[fi] * K + k * size : offs[fi] * K + (k + 1) * size] = a  # noqa: B023

        for k, rf in enumerate(rfs):
            R = int(rf["nReg"])
            ints[lay.I_HEADER + k] = R
            for name, kind in _RF_MEMBERS:
                if name not in _FIELD_OF:
                    continue
                v = rf[name]
                if kind == "p":
                    v = np.asarray(v).T  # rows = projections
                put(_FIELD_OF[name], k, np.asarray(v, dtype=float))
            M = np.asarray(rf["M"], dtype=float)
            put(lay.F_MG, k, np.diag(M).copy())
            if diag:
                for fi, name in ((lay.F_ALPHA, "alpha"), (lay.F_B, "b"), (lay.F_HM, "h")):
                    put(fi, k, np.diag(np.asarray(rf[name], dtype=float)).copy())
            else:
                for fi, name in ((lay.F_M, "M"), (lay.F_D, "D"), (lay.F_ALPHA, "alpha"),
                                 (lay.F_B, "b"), (lay.F_HM, "h")):  # fmt: skip
                    put(fi, k, np.asarray(rf[name], dtype=float))
            # confidence statistics of this library, from the reference's last projection
            # in use (the reference's own confidence bound reads these)
            nd = np.asarray(rf["n_data"], dtype=float)
            r_use = R if nd[R - 1] > 2 * n or R == 1 else R - 1
            put(lay.F_SECVC, k, np.array([rf["sum_e_cv2"][r_use - 1]]))
            put(lay.F_SWC, k, np.array([rf["sum_w"][r_use - 1]]))
            put(lay.F_SSPC, k, np.array([rf["SSp"]]))
        fl.append(f)
        il.append(ints)
    assert len(lay.FIELD_KINDS) == lay.N_FIELDS
    return n, n_out, hp, fl, il


# --------------------------------------------------------------------------- XML


def _fmt_block(values: np.ndarray) -> str:
    """The reference's number format of a vector or matrix: by its first entry."""
    a0 = abs(float(np.ravel(values)[0])) if np.size(values) else 0.0
    return " %12.6e" if (a0 != 0.0 and (a0 >= 1000 or a0 < 0.01)) else " %12.6f"


def _xml_scalar(name: str, v: float, tabs: str) -> str:
    a = abs(v)
    if a == 0.0:
        return f"{tabs}<scalar name='{name}'> 0.0 </scalar>\n"
    f = "%12.6e" if (a >= 1000 or a < 0.01) else "%12.6f"
    return f"{tabs}<scalar name='{name}'> {f % v} </scalar>\n"


def _xml_vector(name: str, v: np.ndarray, tabs: str) -> str:
    v = np.ravel(np.asarray(v, dtype=float))
    f = _fmt_block(v)
    body = "".join(f"{tabs}{f % x}\n" for x in v)
    return f"{tabs}<vector name='{name}' length='{v.size}'>\n{body}{tabs}</vector>\n"


def _xml_matrix(name: str, A: np.ndarray, tabs: str) -> str:
    A = np.asarray(A, dtype=float)
    rows, cols = A.shape
    f = _fmt_block(A[:, 0] if cols else A)  # the reference looks at element (0, 0)
    body = "".join(tabs + "".join(f % x for x in A[i]) + "\n" for i in range(rows))
    return (f"{tabs}<matrix name='{name}' rows='{rows}' columns='{cols}'>\n{body}"
            f"{tabs}</matrix>\n")  # fmt: skip


def _xml_int(name: str, v: int, tabs: str) -> str:
    return f"{tabs}<integer name='{name}'> {int(v)} </integer>\n"


def write_xml(ref: RefModel, path: str | os.PathLike) -> None:
    """Write ``ref`` in the reference's XML format (the text lwpr_write_xml writes)."""
    t1, t3 = "\t", "\t\t\t"
    out = ["<?xml version='1.0' encoding='US-ASCII' ?>\n",
           f"<LWPR nIn='{ref.n_in}' nOut='{ref.n_out}' kernel='{KERNEL_NAMES[ref.kernel]}'>\n",
           _xml_int("n_data", ref.n_data, t1), _xml_vector("mean_x", ref.mean_x, t1),
           _xml_vector("var_x", ref.var_x, t1)]  # fmt: skip
    for name in ("diag_only", "update_D", "meta"):
        out.append(_xml_int(name, ref.ints[name], t1))
    out.append(_xml_scalar("meta_rate", ref.scalars["meta_rate"], t1))
    out.append(_xml_scalar("penalty", ref.scalars["penalty"], t1))
    out.append(_xml_matrix("init_alpha", ref.arrays["init_alpha"], t1))
    out.append(_xml_vector("norm_in", ref.arrays["norm_in"], t1))
    out.append(_xml_vector("norm_out", ref.arrays["norm_out"], t1))
    out.append(_xml_matrix("init_D", ref.arrays["init_D"], t1))
    out.append(_xml_matrix("init_M", ref.arrays["init_M"], t1))
    for name, _ in _HP_SCALARS[2:]:
        out.append(_xml_scalar(name, ref.scalars[name], t1))
    for o in range(ref.n_out):
        out.append(f"\t<SubModel out_dim='{o}' numRFS='{len(ref.rfs[o])}'>\n")
        out.append(_xml_int("n_pruned", ref.n_pruned[o], "\t\t"))
        for rf in ref.rfs[o]:
            out.append(f"\t\t<ReceptiveField nReg='{rf['nReg']}'>\n")
            for name, kind in _RF_MEMBERS:
                v = rf[name]
                if kind in ("m", "p"):
                    out.append(_xml_matrix(name, v, t3))
                elif kind in ("r", "i"):
                    out.append(_xml_vector(name, v, t3))
                elif kind == "s":
                    out.append(_xml_scalar(name, v, t3))
                else:
                    out.append(_xml_int(name, v, t3))
            out.append("\t\t</ReceptiveField>\n")
        out.append("\t</SubModel>\n")
    out.append("</LWPR>\n")
    with open(path, "w", encoding="ascii", newline="\n") as fh:
        fh.write("".join(out))


def _numbers(el: ET.Element, count: int, what: str) -> np.ndarray:
    try:
        v = np.array([float(t) for t in (el.text or "").split()])
    except ValueError:
        raise LWPRFormatError(f"{what}: not a list of numbers") from None
    if v.size != count:
        raise LWPRFormatError(f"{what}: {v.size} numbers, expected {count}")
    return v


def _value(el: ET.Element, what: str) -> Any:
    """The value of an <integer>, <scalar>, <vector> or <matrix> element."""
    try:
        if el.tag == "integer":
            return int((el.text or "").strip())
        if el.tag == "scalar":
            return float((el.text or "").strip())
        if el.tag == "vector":
            return _numbers(el, int(el.get("length", "-1")), what)
        if el.tag == "matrix":
            r, c = int(el.get("rows", "-1")), int(el.get("columns", "-1"))
            return _numbers(el, r * c, what).reshape(r, c)
    except LWPRFormatError:
        raise
    except ValueError:
        raise LWPRFormatError(f"{what}: invalid value {el.text!r}") from None
    raise LWPRFormatError(f"{what}: unexpected element <{el.tag}>")


def _members(parent: ET.Element, where: str) -> dict[str, Any]:
    return {el.get("name", ""): _value(el, f"{where} {el.get('name')}")
            for el in parent if el.tag in ("integer", "scalar", "vector", "matrix")}  # fmt: skip


def _need(d: dict, name: str, where: str, shape: tuple | None = None) -> Any:
    if name not in d:
        raise LWPRFormatError(f"{where}: missing {name!r}")
    v = d[name]
    if shape is not None and np.shape(v) != shape:
        raise LWPRFormatError(f"{where}: {name!r} has shape {np.shape(v)}, expected {shape}")
    return v


def read_xml(path: str | os.PathLike) -> RefModel:
    """Read a model file in the reference's XML format; LWPRFormatError if it is not one."""
    src = os.fspath(path)
    try:
        root = ET.parse(src).getroot()
    except ET.ParseError as exc:
        raise LWPRFormatError(f"{src}: not a readable XML file ({exc})") from exc
    if root.tag != "LWPR":
        raise LWPRFormatError(f"{src}: not an LWPR XML file (root <{root.tag}>)")
    try:
        n, n_out = int(root.get("nIn", "0")), int(root.get("nOut", "0"))
    except ValueError:
        raise LWPRFormatError(f"{src}: invalid nIn / nOut") from None
    if n < 1 or n_out < 1:
        raise LWPRFormatError(f"{src}: invalid nIn={n} / nOut={n_out}")
    kname = root.get("kernel", "Gaussian")
    kernels = {"Gaussian": 0, "BiSquare": 1, "Bisquare": 1}
    if kname not in kernels:
        raise LWPRFormatError(f"{src}: unknown kernel {kname!r}")
    top = _members(root, src)
    ref = RefModel(n, n_out, kernel=kernels[kname])
    ref.n_data = int(top.get("n_data", 0))
    ref.mean_x = np.asarray(top.get("mean_x", np.zeros(n)), dtype=float)
    ref.var_x = np.asarray(top.get("var_x", np.zeros(n)), dtype=float)
    ref.ints = {k: int(_need(top, k, src)) for k in ("diag_only", "update_D", "meta")}
    ref.scalars = {k: float(_need(top, k, src)) for k, _ in _HP_SCALARS}
    for k in ("init_alpha", "init_D", "init_M"):
        ref.arrays[k] = np.asarray(_need(top, k, src, (n, n)), dtype=float)
    ref.arrays["norm_in"] = np.asarray(_need(top, "norm_in", src, (n,)), dtype=float)
    ref.arrays["norm_out"] = np.asarray(_need(top, "norm_out", src, (n_out,)), dtype=float)
    subs = [el for el in root if el.tag == "SubModel"]
    if len(subs) != n_out:
        raise LWPRFormatError(f"{src}: {len(subs)} SubModel elements, expected {n_out}")
    ref.rfs = [[] for _ in range(n_out)]
    ref.n_pruned = [0] * n_out
    for sub in subs:
        try:
            o, num = int(sub.get("out_dim", "-1")), int(sub.get("numRFS", "-1"))
        except ValueError:
            raise LWPRFormatError(f"{src}: invalid SubModel attributes") from None
        if not 0 <= o < n_out:
            raise LWPRFormatError(f"{src}: SubModel out_dim={o}")
        ref.n_pruned[o] = int(_members(sub, src).get("n_pruned", 0))
        for el in sub:
            if el.tag == "ReceptiveField":
                ref.rfs[o].append(_read_rf(_members(el, src), el.get("nReg", ""), n,
                                           f"{src} output {o} RF {len(ref.rfs[o])}"))  # fmt: skip
        if len(ref.rfs[o]) != num:
            raise LWPRFormatError(f"{src}: output {o} has {len(ref.rfs[o])} RFs, numRFS={num}")
    return ref


def _read_rf(d: dict, nreg: str, n: int, where: str) -> dict[str, Any]:
    try:
        R = int(nreg)
    except ValueError:
        raise LWPRFormatError(f"{where}: invalid nReg {nreg!r}") from None
    if not 1 <= R <= n:
        raise LWPRFormatError(f"{where}: nReg={R} outside [1, {n}]")
    shapes = {"m": (n, n), "p": (n, R), "r": (R,), "i": (n,), "s": (), "t": ()}
    rf: dict[str, Any] = {"nReg": R}
    for name, kind in _RF_MEMBERS:
        if name in ("var_x", "w") and name not in d:
            rf[name] = np.zeros(n) if name == "var_x" else 0.0
            continue
        v = _need(d, name, where, shapes[kind])
        rf[name] = int(v) if kind == "t" else (float(v) if kind == "s" else np.asarray(v, float))
    return rf


# --------------------------------------------------------------------------- binary


class _Reader:
    def __init__(self, data: bytes, src: str) -> None:
        self.data, self.pos, self.src = data, 0, src

    def take(self, nbytes: int) -> bytes:
        if self.pos + nbytes > len(self.data):
            raise LWPRFormatError(f"{self.src}: truncated reference binary file")
        b = self.data[self.pos : self.pos + nbytes]
        self.pos += nbytes
        return b

    def int(self) -> int:
        return struct.unpack("<i", self.take(4))[0]

    def doubles(self, count: int) -> np.ndarray:
        return np.frombuffer(self.take(8 * count), dtype="<f8").astype(np.float64)

    def matrix(self, rows: int, cols: int) -> np.ndarray:
        return self.doubles(rows * cols).reshape(cols, rows).T.copy()  # column-major

    def tag(self, expected: bytes) -> None:
        got = self.take(4)
        if got != expected:
            raise LWPRFormatError(f"{self.src}: expected {expected!r}, found {got!r}")


def read_binary(path: str | os.PathLike) -> RefModel:
    """Read a model file in the reference's binary format; LWPRFormatError if not one."""
    src = os.fspath(path)
    with open(src, "rb") as fh:
        rd = _Reader(fh.read(), src)
    rd.tag(b"LWPR")
    version = rd.int()
    if version != BINARY_VERSION:
        raise LWPRFormatError(f"{src}: binary version {version}, this library reads {BINARY_VERSION}")
    n, n_out = rd.int(), rd.int()
    if not (1 <= n <= 100_000 and 1 <= n_out <= 100_000):
        raise LWPRFormatError(f"{src}: invalid nIn={n} / nOut={n_out}")
    ref = RefModel(n, n_out, kernel=rd.int())
    if ref.kernel not in (0, 1):
        raise LWPRFormatError(f"{src}: unknown kernel code {ref.kernel}")
    rd.take(max(rd.int(), 0))  # the model's name
    ref.n_data = rd.int()
    ref.mean_x, ref.var_x = rd.doubles(n), rd.doubles(n)
    ref.ints = {k: rd.int() for k in ("diag_only", "update_D", "meta")}
    ref.scalars["meta_rate"], ref.scalars["penalty"] = rd.doubles(2)
    ref.arrays["init_alpha"] = rd.matrix(n, n)
    ref.arrays["norm_in"], ref.arrays["norm_out"] = rd.doubles(n), rd.doubles(n_out)
    ref.arrays["init_D"], ref.arrays["init_M"] = rd.matrix(n, n), rd.matrix(n, n)
    for (name, _), v in zip(_HP_SCALARS[2:], rd.doubles(7), strict=True):
        ref.scalars[name] = float(v)
    for o in range(n_out):
        rd.tag(b"SUBM")
        if rd.int() != o:
            raise LWPRFormatError(f"{src}: sub-models out of order")
        num = rd.int()
        ref.n_pruned.append(rd.int())
        if num < 0:
            raise LWPRFormatError(f"{src}: output {o} numRFS={num}")
        rfs = []
        for _ in range(num):
            rd.tag(b"[RF]")
            R = rd.int()
            if not 1 <= R <= n:
                raise LWPRFormatError(f"{src}: output {o}: nReg={R} outside [1, {n}]")
            rf: dict[str, Any] = {"nReg": R}
            for name, kind in _RF_MEMBERS:
                if kind == "m":
                    rf[name] = rd.matrix(n, n)
                elif kind == "p":
                    rf[name] = rd.matrix(n, R)
                elif kind in ("r", "i"):
                    rf[name] = rd.doubles(R if kind == "r" else n)
                elif kind == "s":
                    rf[name] = float(rd.doubles(1)[0])
                else:
                    rf[name] = rd.int()
            rfs.append(rf)
        ref.rfs.append(rfs)
    rd.tag(b"RPWL")
    return ref


def write_binary(ref: RefModel, path: str | os.PathLike) -> None:
    """Write ``ref`` in the reference's binary format (x86-64 byte order and sizes)."""
    parts: list[bytes] = []

    def ints(*v: int) -> None:
        parts.append(struct.pack(f"<{len(v)}i", *v))

    def dbl(v: Any) -> None:
        parts.append(np.ascontiguousarray(np.ravel(v), dtype="<f8").tobytes())

    def mat(A: np.ndarray) -> None:
        dbl(np.asarray(A, dtype=float).T)  # column-major

    parts.append(b"LWPR")
    ints(BINARY_VERSION, ref.n_in, ref.n_out, ref.kernel, 0, ref.n_data)
    dbl(ref.mean_x)
    dbl(ref.var_x)
    ints(ref.ints["diag_only"], ref.ints["update_D"], ref.ints["meta"])
    dbl([ref.scalars["meta_rate"], ref.scalars["penalty"]])
    mat(ref.arrays["init_alpha"])
    dbl(ref.arrays["norm_in"])
    dbl(ref.arrays["norm_out"])
    mat(ref.arrays["init_D"])
    mat(ref.arrays["init_M"])
    dbl([ref.scalars[name] for name, _ in _HP_SCALARS[2:]])
    for o in range(ref.n_out):
        parts.append(b"SUBM")
        ints(o, len(ref.rfs[o]), ref.n_pruned[o])
        for rf in ref.rfs[o]:
            parts.append(b"[RF]")
            ints(rf["nReg"])
            for name, kind in _RF_MEMBERS:
                if kind in ("m", "p"):
                    mat(rf[name])
                elif kind == "t":
                    ints(rf[name])
                else:
                    dbl(rf[name])
    parts.append(b"RPWL")
    with open(path, "wb") as fh:
        fh.write(b"".join(parts))
