"""The bridges without the hardware: the line format, the Vicon bridge on a stand-in client, and
the LSL bridge on loopback (discovery kept on this machine) with comzmp's own line parser's rules.

    python3 -m pytest -q scripts/bridges
"""

import os
import socket
import sys
import threading

sys.path.insert(0, os.path.dirname(__file__))

import lsl_bridge  # noqa: E402
import vicon_bridge  # noqa: E402
from udp_line import Sender, format_line  # noqa: E402


def test_lines_leave_off_what_is_not_sent_and_refuse_no_com():
    assert format_line(1.5, 0.01) == "1.500000, 0.010000\n"
    assert format_line(1.5, 0.01, 1.02, -0.003, 686.0) == "1.500000, 0.010000, 1.02000, -0.003000, 686.00\n"
    assert format_line(1.5, 0.01, None, 0.002) == "1.500000, 0.010000, nan, 0.002000\n"
    assert format_line(1.5, float("nan")) is None
    assert format_line(None, 0.1) is None


class FakeVicon:
    """The calls of pyvicon-datastream the bridge makes, on a recording of frames."""

    def __init__(self, frames, rate=100.0):
        self.frames, self.rate, self.k = frames, rate, -1

    def get_frame(self):
        self.k += 1
        return "ok" if self.k < len(self.frames) else "none"

    def get_frame_number(self):
        return 1000 + min(self.k, len(self.frames) - 1)

    def get_frame_rate(self):
        return self.rate

    def get_marker_global_translation(self, subject, name):
        assert (subject, name) == ("S1", "CentreOfMass")
        return self.frames[min(self.k, len(self.frames) - 1)]

    def get_segment_global_translation(self, subject, name):
        return None


def udp_receiver():
    r = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    r.bind(("127.0.0.1", 0))
    r.settimeout(5.0)
    return r


def receive_lines(r, n):
    lines = []
    while len(lines) < n:
        data, _ = r.recvfrom(65536)
        lines += [l for l in data.decode().split("\n") if l]
    return lines


def test_the_vicon_bridge_sends_the_marker_along_the_named_axes_in_metres():
    frames = [[10.0 * k, -5.0 * k, 950.0] if k != 3 else None for k in range(6)]
    r = udp_receiver()
    sender = Sender(r.getsockname())
    n = vicon_bridge.run(FakeVicon(frames), sender, "marker", "S1", "CentreOfMass",
                         vicon_bridge.axis("-y"), vicon_bridge.axis("z"), max_frames=6,
                         is_success=lambda res: res == "ok")
    assert n == 6
    lines = receive_lines(r, 5)  # frame 3 has no marker: no line
    t, x, z = (float(v) for v in lines[1].split(","))
    assert abs(t - 10.01) < 1e-9 and abs(x - 0.005) < 1e-9 and abs(z - 0.95) < 1e-9
    assert len(lines) == 5


def test_the_lsl_bridge_streams_a_loopback_stream_with_discovery_kept_on_this_machine():
    cfg = lsl_bridge.machine_only()
    import pylsl

    name = f"comzmp-test-{os.getpid()}"
    info = pylsl.StreamInfo(name, "Balance", 4, 1000.0, "float32", name)
    chans = info.desc().append_child("channels")
    for label in ("com_x", "com_z", "cop_x", "fz"):
        chans.append_child("channel").append_child_value("label", label)
    outlet = pylsl.StreamOutlet(info)
    found = pylsl.resolve_byprop("name", name, timeout=10.0)
    assert found, "the loopback stream was not found"
    inlet = pylsl.StreamInlet(found[0])
    mapping = lsl_bridge.resolve_mapping({"x": "com_x", "z": "1", "zmp": "cop_x", "fz": 3},
                                         lsl_bridge.channel_labels(inlet.info()))
    assert mapping == {"x": 0, "z": 1, "zmp": 2, "fz": 3}
    r = udp_receiver()
    sender = Sender(r.getsockname())
    # Opened before the bridge's thread takes the inlet (an inlet is used by one thread).
    inlet.open_stream(timeout=5.0)
    got = {}
    t = threading.Thread(target=lambda: got.setdefault(
        "n", lsl_bridge.run(inlet, sender, mapping, 0.001, max_samples=200, idle_timeout_s=5.0)))
    t.start()
    import time

    time.sleep(0.2)
    for k in range(200):
        outlet.push_sample([10.0 + k, 1000.0, 12.0 + k, 686.0])
        time.sleep(0.001)
    t.join(timeout=20)
    assert got.get("n") == 200
    lines = receive_lines(r, 200)
    xs = [float(l.split(",")[1]) for l in lines]
    assert xs == [round(0.001 * (10.0 + k), 6) for k in range(200)]
    f = lines[7].split(",")
    assert abs(float(f[2]) - 1.0) < 1e-9 and abs(float(f[3]) - 0.019) < 1e-9 and abs(float(f[4]) - 686.0) < 1e-9
    ts = [float(l.split(",")[0]) for l in lines]
    assert all(b > a for a, b in zip(ts, ts[1:]))
    os.remove(cfg)
