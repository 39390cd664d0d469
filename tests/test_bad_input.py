"""Bad input to cards, URDFs, ``run``, ``sweep``, ``compare`` and ``urdf -o`` (issue 25): a
clear message and exit status 2, never a traceback;
the URDF a card writes is well-formed XML whatever the card says; outputs replace only
regular files."""

from __future__ import annotations

import json
import os
import re
import socket
import stat
import threading
import time
import xml.dom.minidom
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from ppp_pin import cards, compare, experiments, robots, sweep
from ppp_pin._files import save_result
from ppp_pin.cards import CardError
from ppp_pin.cli import main
from ppp_pin.errors import ExperimentError, OutputTargetError, URDFError
from ppp_pin.robot import data_dir, load_robot
from ppp_pin.studies import execution

NAME = "joint_pd_gravity"
RRP = (data_dir() / "rrp.toml").read_text()


def _status(capsys, *args: str) -> tuple[int, str]:
    status = main(list(args))
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return status, err


def _card(tmp_path: Path, text: str, name: str = "card.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# --- cards: numbers and angles ------------------------------------------------------------


@pytest.mark.parametrize(
    ("edit", "key", "word"),
    [
        (("a = 0.35", "a = 1" + "0" * 400), "joints[0].a", "out of range"),
        (("d = 0.4", "d = -1" + "0" * 400), "joints[0].d", "out of range"),
        (('alpha = "pi"', 'alpha = "pi/0"'), "joints[1].alpha", "divides by zero"),
        (('alpha = "pi"', 'alpha = "-pi / 0.0"'), "joints[1].alpha", "divides by zero"),
        (('alpha = "pi"', 'alpha = "' + "9" * 400 + '*pi"'), "joints[1].alpha", "out of range"),
    ],
)
def test_card_numbers_out_of_range_are_card_errors(tmp_path, capsys, edit, key, word):
    assert edit[0] in RRP
    path = _card(tmp_path, RRP.replace(edit[0], edit[1], 1))
    with pytest.raises(CardError, match=re.escape(key) + ".*" + word) as info:
        cards.load_card(path)
    assert len(str(info.value)) < 300  # a 400-digit number is not repeated whole
    status, err = _status(capsys, "urdf", str(path))
    assert status == 2 and key in err and len(err.splitlines()) == 1
    status, err = _status(capsys, "sweep", NAME, "--robot", str(path), "--set", "Kp=100",
                          "--out", str(tmp_path / "sweep"), "--no-progress")
    assert status == 2 and key in err
    assert not (tmp_path / "sweep" / "sweep.json").exists()


# --- the URDF a card writes is XML --------------------------------------------------------


def _parsed(text: str) -> ET.Element:
    xml.dom.minidom.parseString(text)  # a second, stricter parser (comments included)
    return ET.fromstring(text)


def test_every_shipped_card_writes_well_formed_xml():
    for path in sorted(data_dir().glob("*.toml")):
        root = _parsed(cards.card_to_urdf(cards.load_card(path)))
        assert root.tag == "robot"


@pytest.mark.parametrize(
    "description",
    ["a -- b", "a --- b", "ends with a dash -", "-->", "<!-- x -->", "tab\tand\x01control"],
)
def test_a_description_cannot_break_the_urdf(tmp_path, description):
    text = RRP.replace(
        'description = "RRP SCARA-type arm: shoulder and elbow about vertical axes, quill '
        'moving down."', f"description = {json.dumps(description)}"
    )
    assert text != RRP
    for name in ("card.toml", "my--robot--.toml"):
        card = cards.load_card(_card(tmp_path, text, name))
        root = _parsed(cards.card_to_urdf(card))
        assert [link.get("name") for link in root.findall("link")][:3] == [
            "base_link", "link0", "link1_pivot"
        ]


@pytest.mark.parametrize(
    "color", ['1"/><x/><color rgba="1 1 1', "1 1 1 1 <x/>", "2 0 0 1", "0 0 0 -1", "a b c d"]
)
def test_a_link_colour_must_be_four_numbers_in_0_1(tmp_path, color):
    text = RRP.replace("density = 2700.0 }", f"density = 2700.0, color = {json.dumps(color)} }}",
                       1)
    with pytest.raises(CardError, match=r"joints\[0\]\.link\.color must be 'r g b a'"):
        cards.load_card(_card(tmp_path, text))


def test_a_good_colour_is_written_as_numbers(tmp_path):
    text = RRP.replace("density = 2700.0 }", 'density = 2700.0, color = " 0.5  1 0 0.25 " }', 1)
    root = _parsed(cards.card_to_urdf(cards.load_card(_card(tmp_path, text))))
    colors = [c.get("rgba") for c in root.iter("color")]
    assert colors[0] == "0.5 1 0 0.25"
    assert all(len(c.split()) == 4 for c in colors)


# --- overrides that name the robot --------------------------------------------------------


@pytest.mark.parametrize("command", ["run", "analyze"])
@pytest.mark.parametrize("key", ["robot=rpr", "ee=link2"])
def test_set_robot_or_ee_points_to_the_options(tmp_path, capsys, command, key):
    status, err = _status(capsys, command, NAME, "--robot", "rrp", "--set", key,
                          *(["--out", str(tmp_path)] if command == "run" else []))
    assert status == 2 and "--robot" in err and "--ee" in err
    assert not list(tmp_path.iterdir())


def test_an_ee_without_a_robot_is_the_experiments_own_robots_frame():
    config = experiments.config(NAME, ee="link2")  # was ignored: the report's set-up
    assert config.robot == "ppp" and config.ee == "link2"
    assert not experiments.config(NAME).robot  # the report's own set-up names no robot
    with pytest.raises(Exception, match="no frame 'nowhere'"):
        experiments.config(NAME, ee="nowhere")


def test_a_sweep_ee_is_checked_not_ignored(tmp_path, capsys):
    status, err = _status(capsys, "sweep", NAME, "--set", "ee=nowhere", "--set", "Kp=100",
                          "--out", str(tmp_path), "--no-progress")
    assert status == 2 and "no frame 'nowhere'" in err and "v0000" in err


# --- sweep options ------------------------------------------------------------------------


@pytest.mark.parametrize("text", ["-1e308:1e308", "-1.7e308:1e308"])
def test_a_random_range_too_wide_for_a_float_is_refused(tmp_path, capsys, text):
    status, err = _status(capsys, "sweep", NAME, "--random", f"Kd={text}", "--samples", "2",
                          "--out", str(tmp_path), "--no-progress")
    assert status == 2 and "random range of Kd is too wide" in err
    with pytest.raises(ExperimentError, match="too wide"):
        sweep.variants(NAME, random={"Kd": (-1e308, 1e308)}, samples=2)


def test_an_empty_scheduler_address_is_refused(tmp_path, capsys):
    status, err = _status(capsys, "sweep", NAME, "--set", "Kp=100", "--scheduler", "",
                          "--out", str(tmp_path), "--no-progress")
    assert status == 2 and "--scheduler needs an address" in err
    assert not (tmp_path / "sweep.json").exists()


class _Loopback:
    """A TCP server on 127.0.0.1 that sends ``reply`` to every connection and then keeps it
    open, silent, until stopped (``reply`` b"": accepts and never answers)."""

    def __init__(self, reply: bytes) -> None:
        self.reply = reply
        self.server = socket.create_server(("127.0.0.1", 0))
        self.server.settimeout(0.2)
        self.port = self.server.getsockname()[1]
        self.stop = threading.Event()
        self.connections: list[socket.socket] = []
        self.thread = threading.Thread(target=self._serve, daemon=True)

    def _serve(self) -> None:
        while not self.stop.is_set():
            try:
                connection, _ = self.server.accept()
            except TimeoutError:
                continue
            self.connections.append(connection)
            if self.reply:
                connection.sendall(self.reply)

    def __enter__(self) -> _Loopback:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join(timeout=5)
        for connection in self.connections:
            connection.close()
        self.server.close()


@pytest.mark.parametrize(
    ("reply", "message"),
    [
        (b"\xff" * 64, "claims 18,446,744,073,709,551,615 bytes"),
        (b"HTTP/1.1 400 Bad Request\r\n\r\n", "claims"),
        ((16).to_bytes(8, "little") + b"\x00" * 16, "does not decode"),
        (b"", "no handshake within 1 s"),
    ],
)
def test_a_scheduler_that_is_not_dask_is_refused_in_bounded_time(
    tmp_path, capsys, monkeypatch, reply, message
):
    pytest.importorskip("distributed")
    monkeypatch.setattr(execution, "SCHEDULER_TIMEOUT", 1.0)
    with _Loopback(reply) as server:
        start = time.monotonic()
        status, err = _status(capsys, "sweep", NAME, "--set", "Kp=100", "--scheduler",
                              f"tcp://127.0.0.1:{server.port}", "--out", str(tmp_path),
                              "--no-progress")
        elapsed = time.monotonic() - start
    assert status == 2 and "is not a Dask scheduler" in err and message in err, err
    assert elapsed < 30  # a bound, not a speed: the silent server is given up after 1 s
    assert not (tmp_path / "sweep.json").exists()


def test_a_dask_scheduler_passes_the_handshake_check():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp://",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        sweep.check_scheduler(cluster.scheduler_address, timeout=5.0)


# --- compare --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    for folder, kp in (("a", 100.0), ("b", 400.0)):
        experiments.run(NAME, duration=0.2, Kp=kp).save(root / folder, plot=False)
    return root


def _copy_runs(two_runs: Path, tmp_path: Path) -> tuple[Path, Path]:
    import shutil

    shutil.copytree(two_runs, tmp_path / "runs")
    return tmp_path / "runs" / "a", tmp_path / "runs" / "b"


def test_compare_refuses_a_truncated_npz(two_runs, tmp_path, capsys):
    a, b = _copy_runs(two_runs, tmp_path)
    npz = b / f"{NAME}.npz"
    npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 2])
    status, err = _status(capsys, "compare", str(a), str(b), "-o", str(tmp_path / "c.png"))
    assert status == 2 and "cannot read the saved run" in err and f"{NAME}.npz" in err
    assert not (tmp_path / "c.png").exists()


def test_compare_refuses_runs_of_different_joint_counts(two_runs, tmp_path, capsys):
    a, b = _copy_runs(two_runs, tmp_path)
    npz = b / f"{NAME}.npz"
    with np.load(npz) as data:
        arrays = {key: data[key] for key in data.files}
    arrays.update(q=arrays["q"][:, :2], tau=arrays["tau"][:, :2])  # a 2-joint run's arrays
    with open(npz, "wb") as stream:
        np.savez(stream, **arrays)
    status, err = _status(capsys, "compare", str(a), str(b), "-o", str(tmp_path / "c.png"))
    assert status == 2 and "same number of joints" in err and "[2, 3]" in err


def test_compare_refuses_a_json_of_another_run(two_runs, tmp_path, capsys):
    a, b = _copy_runs(two_runs, tmp_path)
    (b / f"{NAME}.json").write_text((a / f"{NAME}.json").read_text())  # a's metrics, b's curves
    status, err = _status(capsys, "compare", str(a), str(b), "-o", str(tmp_path / "c.png"))
    assert status == 2 and "are not one run's files" in err
    with pytest.raises(ExperimentError, match="run_id"):
        compare.load([a, b])


# --- outputs replace only regular files ---------------------------------------------------


def _non_regular(tmp_path: Path, kind: str) -> tuple[Path, object]:
    """A target of ``kind`` and what must still be there after a refused write."""
    if kind == "fifo":
        path = tmp_path / "fifo"
        os.mkfifo(path)
        return path, "fifo"
    if kind == "symlink":
        kept = tmp_path / "kept.txt"
        kept.write_text("kept")
        path = tmp_path / "link"
        path.symlink_to(kept)
        return path, kept
    if kind == "dangling":
        path = tmp_path / "dangling"
        path.symlink_to(tmp_path / "nowhere")
        return path, None
    if kind == "folder":
        path = tmp_path / "folder"
        path.mkdir()
        return path, "folder"
    path = tmp_path / "null"  # a private twin of /dev/null: /dev/null itself is never risked
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("making a character device needs root")
    return path, "device"


def _unchanged(path: Path, kept: object, tmp_path: Path) -> None:
    if kept == "fifo":
        assert path.is_fifo()
    elif kept == "folder":
        assert path.is_dir() and not list(path.iterdir())
    elif kept == "device":
        assert path.is_char_device()
    else:
        assert path.is_symlink()
        if isinstance(kept, Path):
            assert kept.read_text() == "kept"
    assert not (tmp_path / ".ppp-pin-tmp").exists()


KINDS = ["fifo", "symlink", "dangling", "folder", "device"]


@pytest.mark.parametrize("kind", KINDS)
def test_urdf_o_replaces_only_a_regular_file(tmp_path, capsys, kind):
    target, kept = _non_regular(tmp_path, kind)
    status, err = _status(capsys, "urdf", str(data_dir() / "rrp.toml"), "-o", str(target))
    assert status == 2 and "replaces only regular files" in err
    _unchanged(target, kept, tmp_path)


@pytest.mark.parametrize("kind", ["fifo", "symlink", "device"])
def test_view_html_and_compare_o_replace_only_a_regular_file(two_runs, tmp_path, capsys, kind):
    target, kept = _non_regular(tmp_path, kind)
    status, err = _status(capsys, "view", NAME, "--html", str(target))
    assert status == 2 and "replaces only regular files" in err
    status, err = _status(capsys, "compare", str(two_runs / "a"), str(two_runs / "b"), "-o",
                          str(target))
    assert status == 2 and "replaces only regular files" in err
    _unchanged(target, kept, tmp_path)


@pytest.mark.parametrize("kind", ["fifo", "symlink"])
@pytest.mark.parametrize("file", sweep.FILES)
def test_sweep_files_replace_only_regular_files_before_anything_runs(
    tmp_path, capsys, monkeypatch, kind, file
):
    calls = []
    monkeypatch.setattr(execution, "run_batch", lambda *a: calls.append(a) or [])
    out = tmp_path / "out"
    out.mkdir()
    target, _ = _non_regular(tmp_path, kind)
    os.replace(target, out / file)
    status, err = _status(capsys, "sweep", NAME, "--set", "Kp=100", "--workers", "1",
                          "--out", str(out), "--no-progress")
    assert status == 2 and "replaces only regular files" in err and file in err
    assert calls == [] and sorted(p.name for p in out.iterdir()) == [file]


def test_a_run_s_files_replace_only_regular_files(tmp_path):
    result = experiments.run(NAME, duration=0.05)
    kept = tmp_path / "kept.npz"
    kept.write_bytes(b"kept")
    (tmp_path / f"{NAME}.npz").symlink_to(kept)
    with pytest.raises(OutputTargetError, match="symbolic link"):
        save_result(result, tmp_path)
    assert kept.read_bytes() == b"kept" and not (tmp_path / f"{NAME}.json").exists()


# --- robots: a long card name, a long chain of fixed links, mimic joints ------------------


def test_a_card_with_a_long_name_is_cached_under_a_short_file_name(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setenv("HOME", str(tmp_path / "no-home"))  # not writable: not there
    (tmp_path / "no-home").write_text("a file, so no folder can be made in it")
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    card = cards.load_card(_card(tmp_path, RRP.replace('name = "rrp"', f'name = "{"r" * 250}"')))
    path = robots.card_urdf_path(card)
    assert path.parent == tmp_path / "tmp" / f"ppp-pin-cards-{os.getuid()}"
    assert len(path.name.encode()) <= 255 and path.read_text() == cards.card_to_urdf(card)
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # no staging left


def _chain_of_fixed_links(path: Path, count: int) -> Path:
    inertia = 'ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"'
    lines = ['<robot name="long">', '<link name="base"/>',
             f'<link name="l1"><inertial><mass value="1"/><inertia {inertia}/></inertial></link>',
             '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
             '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>']
    parent = "l1"
    for i in range(count):
        lines += [f'<link name="f{i}"/>', f'<joint name="fj{i}" type="fixed"><parent '
                  f'link="{parent}"/><child link="f{i}"/><origin xyz="0 0 0.001"/></joint>']
        parent = f"f{i}"
    path.write_text("\n".join([*lines, "</robot>"]))
    return path


def test_a_urdf_of_3000_fixed_links_loads_and_a_bad_ee_is_said_shortly(tmp_path, capsys):
    path = _chain_of_fixed_links(tmp_path / "long.urdf", 3000)
    robot = load_robot(path, ee_frame="f2999")
    assert robot.nv == 1 and robot.model.nframes > 6000
    status, err = _status(capsys, "list", "--robot", str(path), "--ee", "f29999")
    assert status == 2 and len(err) < 2000 and "closest" in err and "'f2999'" in err


def test_a_loop_in_the_link_tree_is_named_shortly(tmp_path):
    path = _chain_of_fixed_links(tmp_path / "loop.urdf", 50)
    text = path.read_text()
    assert '<parent link="l1"/><child link="f0"/>' in text
    path.write_text(text.replace('<parent link="l1"/><child link="f0"/>',
                                 '<parent link="f49"/><child link="f0"/>'))  # f0 ... f49 a ring
    with pytest.raises(URDFError, match="the joints form a loop through") as info:
        load_robot(path)
    assert "and 39 more (51 in all)" in str(info.value) and len(str(info.value)) < 1000


def test_a_mimic_joint_is_refused_with_the_word_unless_locked(tmp_path):
    inertia = 'ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"'
    link = ('<link name="{0}"><inertial><mass value="1"/><inertia ' + inertia
            + '/></inertial></link>')
    joint = ('<joint name="{0}" type="revolute"><parent link="{1}"/><child link="{2}"/>'
             '<origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>'
             '<limit lower="-1" upper="1" effort="10" velocity="1"/>{3}</joint>')
    text = "\n".join([
        '<robot name="mimic">', '<link name="base"/>', link.format("l1"), link.format("l2"),
        joint.format("j1", "base", "l1", ""),
        joint.format("j2", "l1", "l2", '<mimic joint="j1" multiplier="2"/>'), "</robot>",
    ])
    path = tmp_path / "mimic.urdf"
    path.write_text(text)
    with pytest.raises(URDFError, match=r"joint 'j2' mimics joint 'j1' \(<mimic>\)"):
        load_robot(path)
    assert load_robot(path, ee_frame="l2", locked_joints=["j2"]).nv == 1
