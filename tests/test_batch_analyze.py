"""`fibrobot analyze` over many images: --jobs N processes give the serial
run's output, bad --jobs values are one line, progress only on a terminal."""

from __future__ import annotations

import io

import cv2
import pytest

from fibrobot_core.cli import main
from fibrobot_core.cli.batch import Progress
from fibrobot_core.sim.render import render_top_view
from fibrobot_core.sim.scene import random_fiber_scene

UM = 2.24


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    folder = tmp_path_factory.mktemp("frames")
    paths = []
    for seed in range(5):
        scene = random_fiber_scene(40 + seed, n_fibers=3, field_um=(700.0, 600.0), length_um=(250.0, 450.0),
                                   width_um=(14.0, 30.0), min_gap_um=40.0)
        image, _ = render_top_view(scene, um_per_px=UM, image_shape=(270, 320), seed=seed)
        path = folder / f"frame{seed}.png"
        cv2.imwrite(str(path), image)
        paths.append(str(path))
    (folder / "broken.png").write_bytes(b"not a picture")
    # the same stem in another folder: the overlays are numbered in the order given
    (folder / "again").mkdir()
    twin = folder / "again" / "frame0.png"
    twin.write_bytes((folder / "frame0.png").read_bytes())
    return paths[:2] + [str(folder / "broken.png")] + paths[2:] + [str(twin)]


def run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def _analyse(images, folder, jobs, capsys):
    code, stdout, err = run(["analyze", *images, "--um-per-px", str(UM), "--json", str(folder / "r.json"),
                             "--overlay-dir", str(folder / "overlays"), "--jobs", jobs], capsys)
    text = (folder / "r.json").read_text().replace(str(folder), "OUT")
    overlays = {p.name: p.read_bytes() for p in sorted((folder / "overlays").iterdir())}
    return code, stdout, err, text, overlays


@pytest.mark.parametrize("jobs", ["2", "3"])
def test_jobs_give_the_serial_output(jobs, images, tmp_path, capsys, monkeypatch):
    import fibrobot_core.cli.batch as batch

    serial = _analyse(images, tmp_path / "serial", "1", capsys)
    from_workers = []
    submit = batch.ProcessPoolExecutor.submit

    def counted(pool, fn, *a):
        future = submit(pool, fn, *a)
        future.add_done_callback(lambda f: from_workers.append(not f.cancelled()))
        return future

    monkeypatch.setattr(batch.ProcessPoolExecutor, "submit", counted)
    parallel = _analyse(images, tmp_path / "parallel", jobs, capsys)
    assert sum(from_workers) >= 1  # the workers did analyse images
    assert serial[0] == parallel[0] == 2  # the broken image is bad input; the others are analysed
    assert "broken.png" in serial[2] and serial[2] == parallel[2]  # the same lines, in the same order
    assert serial[3] == parallel[3]
    assert '"class": "fiber"' in serial[3]
    assert serial[4].keys() == parallel[4].keys() and len(serial[4]) == 6
    assert "frame0_2_overlay.png" in serial[4]
    assert all(serial[4][k] == parallel[4][k] for k in serial[4])


@pytest.mark.parametrize("value", ["abc", "-1", "65", "1.5", ""])
def test_bad_jobs_values_are_one_line(value, images, capsys):
    code, out, err = run(["analyze", images[0], "--um-per-px", str(UM), "--jobs", value], capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("fibrobot: error: --jobs") and repr(value) in err


def test_jobs_is_refused_for_stereo_pairs(images, capsys):
    code, _, err = run(["analyze", images[0], images[1], "--mode", "dry-fiber", "--camera-matrices", "m.json",
                        "--jobs", "2"], capsys)
    assert code == 2 and err.count("\n") == 1 and "--jobs" in err


def test_no_progress_line_in_a_pipe(images, tmp_path, capsys):
    code, _, err = run(["analyze", images[0], images[1], "--um-per-px", str(UM), "--json", str(tmp_path / "r.json")],
                       capsys)
    assert code == 0 and err == ""


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_on_a_terminal_counts_and_keeps_messages_on_their_own_lines():
    stream = Terminal()
    ticks = iter([0.0, 1.0, 2.0])
    progress = Progress(2, stream, clock=lambda: next(ticks))
    progress.step()
    progress.say(lambda m: stream.write(m + "\n"), "fibrobot: warning: something")
    progress.step()
    progress.finish()
    text = stream.getvalue()
    assert "analysed 1/2 images (1.0 per s)" in text and "analysed 2/2 images (1.0 per s)" in text
    assert "\r\x1b[Kfibrobot: warning: something\n" in text and text.endswith("\n")
    quiet = io.StringIO()
    silent = Progress(2, quiet)
    silent.step()
    silent.finish()
    assert quiet.getvalue() == ""


@pytest.mark.parametrize("entries", [[], [{"path": "a.png", "objects": [{"id": 1, "path_px": [[1, 2], [3, 4]],
                                                                          "reason": "line\nbreak ü"}]},
                                         {"path": "b.png", "objects": [], "warnings": ["x"]}]])
def test_the_document_is_the_one_json_text_writes(entries):
    from fibrobot_core.cli.batch import document_text, entry_text
    from fibrobot_core.files import json_text

    expected = json_text({"schema_version": 1, "images": entries}, indent=1, allow_nan=False)
    assert document_text(1, [entry_text(e) for e in entries]) == expected
