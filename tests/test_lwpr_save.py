"""LWPR.save writes regular files only, with the mode an ordinary open gives."""

from __future__ import annotations

import os
import socket
import stat

import numpy as np
import pytest

from motorlearn.lwpr import LWPR


@pytest.fixture
def model():
    m = LWPR(2, 1, init_D=25.0)
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (50, 2))
    m.partial_fit(X, np.sin(X[:, :1]))
    return m


def _umask() -> int:
    u = os.umask(0)
    os.umask(u)
    return u


def test_new_and_existing_files_get_the_usual_mode(model, tmp_path):
    p = tmp_path / "m.lwpr"
    model.save(p)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~_umask()
    model.save(p)  # replacing an existing regular file
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~_umask()
    assert LWPR.load(p).n_rfs == model.n_rfs
    assert [q.name for q in tmp_path.iterdir()] == ["m.lwpr"]  # no temporary left


def test_a_symlink_keeps_pointing_at_the_saved_file(model, tmp_path):
    real = tmp_path / "real.lwpr"
    model.save(real)
    link = tmp_path / "link.lwpr"
    link.symlink_to(real)
    model.save(link)
    assert link.is_symlink() and LWPR.load(link).n_rfs == model.n_rfs


def _fifo(tmp_path):
    p = tmp_path / "fifo"
    os.mkfifo(p)
    return p


def _socket(tmp_path):
    p = tmp_path / "sock"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(p))
    return p


@pytest.mark.parametrize(("case", "make", "kind"), [
    ("/dev/full", lambda t: "/dev/full", "a device"),
    ("/dev/null", lambda t: "/dev/null", "a device"),
    ("a FIFO", _fifo, "a FIFO"),
    ("a socket", _socket, "a socket"),
    ("a directory", lambda t: t, "a directory"),
])
def test_non_regular_targets_are_refused_and_left_alone(model, tmp_path, case, make, kind):
    target = make(tmp_path)
    before = os.stat(target)
    with pytest.raises(ValueError, match=f"is {kind}; LWPR.save writes a regular file"):
        model.save(target)
    after = os.stat(target)
    assert (after.st_mode, after.st_ino, after.st_rdev) == (before.st_mode, before.st_ino,
                                                            before.st_rdev)
    assert not [q for q in tmp_path.iterdir() if q.name.startswith(".")]  # no temporary left
