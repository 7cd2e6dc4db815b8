"""Lab Streaming Layer to `comzmp live --source udp:PORT`.

Reads one LSL stream (by name or type) whose channels carry the lateral COM and optionally the COM
height, the lateral ZMP (the feet's net COP) and the feet's vertical force, and sends each sample
as a line of comzmp's UDP protocol, time-stamped with the LSL time of the sample (corrected to this
machine's clock).

    python3 scripts/bridges/lsl_bridge.py --name Balance --x 0 --z 2 --zmp 3 --fz 4 \\
        --scale 0.001 --to 127.0.0.1:9000

`--x`, `--z`, `--zmp`, `--fz`: channel numbers (0-based) or labels (from the stream's
`desc/channels/channel/label`). `--scale` multiplies the lengths (0.001 for mm); forces are sent
as they come (N). Needs `pip install pylsl` (its wheels carry liblsl).

LSL discovers streams over multicast. To keep discovery on this machine, point liblsl at a config
file (environment variable LSLAPICFG) before starting; `--machine-only` writes one and sets it:

    [ports]
    IPv6 = disable
    [multicast]
    ResolveScope = machine
    MachineAddresses = {127.0.0.1}
    [lab]
    KnownPeers = {}
"""

import argparse
import os
import sys
import tempfile

from udp_line import Sender, format_line, parse_address

# Discovery on this machine only: machine scope, its one multicast address the loopback one, no
# IPv6 (whose machine-scope group would otherwise be added), no known peers elsewhere.
MACHINE_ONLY_CFG = (
    "[ports]\nIPv6 = disable\n"
    "[multicast]\nResolveScope = machine\nMachineAddresses = {127.0.0.1}\n"
    "[lab]\nKnownPeers = {}\n"
)


def machine_only():
    """Set LSLAPICFG to a config that keeps discovery on this machine (before pylsl loads)."""
    fd, path = tempfile.mkstemp(prefix="comzmp-lsl-", suffix=".cfg")
    with os.fdopen(fd, "w") as f:
        f.write(MACHINE_ONLY_CFG)
    os.environ["LSLAPICFG"] = path
    return path


def channel_labels(info):
    """The stream's channel labels from its description (empty strings where none)."""
    labels = []
    ch = info.desc().child("channels").child("channel")
    for _ in range(info.channel_count()):
        labels.append(ch.child_value("label"))
        ch = ch.next_sibling()
    return labels


def resolve_mapping(spec, labels):
    """Channel numbers for {"x": ..., "z": ..., ...} given as numbers or labels."""
    out = {}
    for key, v in spec.items():
        if v is None:
            continue
        if isinstance(v, int) or str(v).isdigit():
            i = int(v)
        elif v in labels:
            i = labels.index(v)
        else:
            raise SystemExit(f"lsl_bridge: --{key} {v!r}: no channel of that label (labels: {', '.join(labels) or 'none'})")
        if not 0 <= i < len(labels):
            raise SystemExit(f"lsl_bridge: --{key} {i}: the stream has {len(labels)} channels")
        out[key] = i
    if "x" not in out:
        raise SystemExit("lsl_bridge: --x (the lateral COM's channel) is needed")
    return out


def line_of(t_s, sample, mapping, scale):
    """The protocol line of one sample."""
    get = lambda k, s: None if k not in mapping else float(sample[mapping[k]]) * s
    return format_line(t_s, get("x", scale), get("z", scale), get("zmp", scale), get("fz", 1.0))


def run(inlet, sender, mapping, scale, max_samples=None, idle_timeout_s=None):
    """Pull samples from `inlet` and send them until `max_samples` or `idle_timeout_s` without any."""
    import time

    offset = inlet.time_correction(timeout=5.0)
    n = 0
    idle_since = time.monotonic()
    while max_samples is None or n < max_samples:
        samples, stamps = inlet.pull_chunk(timeout=0.1)
        if not stamps:
            if idle_timeout_s is not None and time.monotonic() - idle_since > idle_timeout_s:
                break
            continue
        idle_since = time.monotonic()
        for s, t in zip(samples, stamps):
            sender.send(line_of(t + offset, s, mapping, scale))
            n += 1
        sender.flush()
    return n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--name", help="the LSL stream's name")
    ap.add_argument("--type", help="the LSL stream's type (when no name is given)")
    for k in ("x", "z", "zmp", "fz"):
        ap.add_argument(f"--{k}", help=f"channel of {k} (number or label)")
    ap.add_argument("--scale", type=float, default=1.0, help="factor to metres of the lengths (0.001 for mm)")
    ap.add_argument("--to", default="127.0.0.1:9000", help="comzmp live's UDP address (HOST:PORT)")
    ap.add_argument("--machine-only", action="store_true", help="keep LSL discovery on this machine")
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds to look for the stream")
    a = ap.parse_args(argv)
    if a.machine_only:
        machine_only()
    import pylsl

    prop, value = ("name", a.name) if a.name else ("type", a.type)
    if not value:
        raise SystemExit("lsl_bridge: give --name or --type of the stream")
    found = pylsl.resolve_byprop(prop, value, timeout=a.timeout)
    if not found:
        raise SystemExit(f"lsl_bridge: no LSL stream with {prop} {value!r} within {a.timeout} s")
    inlet = pylsl.StreamInlet(found[0])
    mapping = resolve_mapping({"x": a.x, "z": a.z, "zmp": a.zmp, "fz": a.fz}, channel_labels(inlet.info()))
    sender = Sender(parse_address(a.to))
    print(f"lsl_bridge: {found[0].name()} ({found[0].channel_count()} channels at {found[0].nominal_srate()} Hz) to {a.to}", file=sys.stderr)
    try:
        run(inlet, sender, mapping, a.scale)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
