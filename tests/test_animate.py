"""Shape movies (modes/animate.py, `modes animate`): frame count, the side-by-side with an
ibcheck run, t' and the flow-axis arrows."""

from __future__ import annotations

import math

import numpy as np
import pytest

PIL = pytest.importorskip("PIL.Image")

import modes  # noqa: E402
from modes.animate import animate, flow_arrows, load_track, t_prime  # noqa: E402
from modes.cli import main  # noqa: E402


def _tiny_run(tmp_path):
    sc = modes.thesis_scene(noise=False, M=8).replace(
        shape=modes.Ellipse(axis_ratio=0.8, seed_amplitude=1e-4), t_end=0.006
    )
    res = modes.simulate(sc, "etd2", 1e-4, save_every=2)
    assert res.status == 0
    (tmp_path / "run").mkdir()
    res.save(tmp_path / "run" / "result")
    return res


def test_gif_has_the_requested_frames(tmp_path):
    """7 frames asked for, from a run with 31 saves: the GIF holds 7 frames (counted by
    pillow); asking for more frames than saves gives one frame per save."""
    res = _tiny_run(tmp_path)
    out = animate(tmp_path / "run", tmp_path / "m.gif", n_frames=7, dpi=40)
    with PIL.open(out) as im:
        assert im.n_frames == 7
    out2 = animate(res, tmp_path / "all.gif", n_frames=1000, dpi=30)
    with PIL.open(out2) as im:
        assert im.n_frames == len(res.t) == 31


def test_cli_animate_writes_a_gif(tmp_path, capsys):
    _tiny_run(tmp_path)
    assert main(["animate", str(tmp_path / "run"), "--frames", "3", "--dpi", "30",
                 "--out", str(tmp_path / "c.gif")]) == 0  # fmt: skip
    with PIL.open(tmp_path / "c.gif") as im:
        assert im.n_frames == 3
    assert main(["animate", str(tmp_path / "nowhere")]) == 2  # one-line error, exit 2
    assert "does not exist" in capsys.readouterr().err


def test_bad_suffix_is_a_value_error(tmp_path):
    res = _tiny_run(tmp_path)
    with pytest.raises(ValueError, match="gif or .mp4"):
        animate(res, tmp_path / "m.avi")


def test_side_by_side_with_an_ibcheck_run(tmp_path):
    """A modes run and a tiny ibcheck run of one scene in one movie; the IB file is read from
    its .npz (its node curve, centred). Frames: 5 over the shared time range."""
    ibcheck = pytest.importorskip("ibcheck")
    sc = modes.thesis_scene(noise=False, M=8).replace(t_end=0.002)
    ib = ibcheck.simulate(sc, ibcheck.IBSettings(n=32, N=64, save_every=10))
    ib.save(str(tmp_path / "ib.npz"))
    tr = load_track(tmp_path / "ib.npz")
    assert np.allclose(tr.x.mean(axis=1), 0.0, atol=1e-2)  # centred node curve
    res = modes.simulate(sc, "etd2", 1e-4, save_every=1)
    out = animate([res, tmp_path / "ib.npz"], tmp_path / "both.gif", n_frames=5, dpi=30)
    with PIL.open(out) as im:
        assert im.n_frames == 5
    (tmp_path / "run").mkdir()
    res.save(tmp_path / "run" / "result")
    argv = ["animate", str(tmp_path / "run"), "--with", str(tmp_path / "ib.npz"),
            "--frames", "4", "--dpi", "30", "--out", str(tmp_path / "cli.gif")]  # fmt: skip
    assert main(argv) == 0
    with PIL.open(tmp_path / "cli.gif") as im:
        assert im.n_frames == 4


def test_t_prime_of_the_thesis_reversal_is_one():
    """The thesis reverses at t' = S t = 1 (S = 4 1/s, t = 0.25 s): t' of the scene's t0 is 1."""
    sc = modes.thesis_scene()
    assert math.isclose(t_prime(sc.flow.t0, sc.flow.chi, sc.params.lam), 1.0, rel_tol=1e-9)


def test_arrows_point_out_along_x_for_positive_chi():
    """u_inf = gamma_dot (x, -y) for chi > 0: the extension arrows' heads lie on the x axis
    outside the tails; for chi < 0 on the y axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    for chi, axis in ((5.0, 0), (-5.0, 1)):
        arts = flow_arrows(ax, chi)
        ext = [a for a in arts if hasattr(a, "arrow_patch") and a.arrowprops["color"] == "C3"]
        assert len(ext) == 2
        for a in ext:
            head, tail = np.array(a.xy), np.array(a.xyann)
            assert abs(head[1 - axis]) < 1e-12 and abs(head[axis]) > abs(tail[axis])
    plt.close(fig)


def test_mp4_without_ffmpeg_is_a_clear_error(tmp_path):
    from modes.animate import ffmpeg_available

    if ffmpeg_available():
        pytest.skip("ffmpeg is on the PATH here")
    res = _tiny_run(tmp_path)
    with pytest.raises(ValueError, match="ffmpeg"):
        animate(res, tmp_path / "m.mp4")


def test_cli_animate_says_how_many_frames_it_wrote(tmp_path, capsys):
    """--frames 60 from a run with 31 saves: the message names the 31 frames written (counted
    by pillow here) and why. Failed on main: it said "(60 frames)" and wrote fewer (issue 21)."""
    _tiny_run(tmp_path)
    assert main(["animate", str(tmp_path / "run"), "--frames", "60", "--dpi", "20",
                 "--out", str(tmp_path / "c.gif")]) == 0  # fmt: skip
    out = capsys.readouterr().out
    with PIL.open(tmp_path / "c.gif") as im:
        n = im.n_frames
    assert n == 31 and f": {n} frames (60 asked for; the run has 31 saves)" in out, out
