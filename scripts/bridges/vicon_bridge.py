"""Vicon DataStream (Nexus, Tracker) to `comzmp live --source udp:PORT`, through
pyvicon-datastream (`pip install pyvicon-datastream`, which builds Vicon's DataStream SDK).

Sends, for each frame, the COM taken from a subject's marker (e.g. a virtual COM marker) or a
segment's origin, along the lab axes you name, in metres, time-stamped by the frame number over
the frame rate:

    python3 scripts/bridges/vicon_bridge.py --host 192.168.1.20 --marker Subject1:CentreOfMass \\
        --lateral x --vertical z --to 127.0.0.1:9000

pyvicon-datastream exposes no force plate data, so no ZMP is sent: the live display then shows the
COM, and its estimate uses omega^2 = g / z (the height is sent). For the ZMP, use QTM's source
(`--source qtm:`) or a bridge that reads the plates.
"""

import argparse
import sys
import time

from udp_line import Sender, format_line, parse_address

AXES = {"x": 0, "y": 1, "z": 2}


def axis(text):
    """'x', '-y', ... as (index, sign)."""
    sign = -1.0 if text.startswith("-") else 1.0
    key = text.lstrip("+-")
    if key not in AXES:
        raise argparse.ArgumentTypeError(f"{text!r}: use x, y or z, with - to flip")
    return AXES[key], sign


def position(client, kind, subject, name):
    """The marker's or segment's global position (mm), or None when it is not there this frame."""
    if kind == "marker":
        p = client.get_marker_global_translation(subject, name)
    else:
        p = client.get_segment_global_translation(subject, name)
    if p is None or len(p) < 3:
        return None
    return [float(v) for v in p[:3]]


def line_of(client, kind, subject, name, lateral, vertical):
    """The protocol line of the client's current frame (None where the COM is not tracked)."""
    rate = client.get_frame_rate() or 0.0
    if not rate > 0:
        return None
    p = position(client, kind, subject, name)
    if p is None:
        return None
    t = client.get_frame_number() / rate
    along = lambda a: a[1] * p[a[0]] * 1e-3
    return format_line(t, along(lateral), along(vertical))


def run(client, sender, kind, subject, name, lateral, vertical, max_frames=None, is_success=None):
    """Get frames and send them; `is_success(result)` tells a frame from none."""
    n, last = 0, None
    while max_frames is None or n < max_frames:
        r = client.get_frame()
        if is_success is not None and not is_success(r):
            time.sleep(0.001)
            continue
        frame = client.get_frame_number()
        if frame == last:
            continue
        last = frame
        sender.send(line_of(client, kind, subject, name, lateral, vertical))
        n += 1
    sender.flush()
    return n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--host", required=True, help="the Vicon PC (DataStream port 801)")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--marker", help="SUBJECT:MARKER whose position is the COM")
    g.add_argument("--segment", help="SUBJECT:SEGMENT whose origin is the COM")
    ap.add_argument("--lateral", type=axis, default=axis("x"), help="the lab's lateral axis (x, -y, ...)")
    ap.add_argument("--vertical", type=axis, default=axis("z"), help="the lab's vertical axis")
    ap.add_argument("--to", default="127.0.0.1:9000", help="comzmp live's UDP address (HOST:PORT)")
    a = ap.parse_args(argv)
    kind, spec = ("marker", a.marker) if a.marker else ("segment", a.segment)
    subject, _, name = spec.partition(":")
    if not subject or not name:
        raise SystemExit(f"vicon_bridge: --{kind} {spec!r}: give SUBJECT:NAME")
    import pyvicon_datastream as pv

    client = pv.PyViconDatastream()
    if client.connect(a.host) != pv.Result.Success:
        raise SystemExit(f"vicon_bridge: cannot connect to the DataStream at {a.host}")
    (client.enable_marker_data if kind == "marker" else client.enable_segment_data)()
    client.set_stream_mode(pv.StreamMode.ServerPush)
    print(f"vicon_bridge: {kind} {subject}:{name} from {a.host} to {a.to}", file=sys.stderr)
    try:
        run(client, Sender(parse_address(a.to)), kind, subject, name, a.lateral, a.vertical,
            is_success=lambda r: r == pv.Result.Success)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
