"""Hostile clients against the release binary's servers (run by tests/adversarial.sh, in CI).

Each probe asserts behaviour: the other clients are served, the hostile one is cut off or
refused, and the server stays up.
"""
import json
import os
import socket
import subprocess
import sys
import time

BIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/pbbot"


def start(args, marker):
    """Starts a server and returns (process, "host:port") from its first log line with `marker`."""
    p = subprocess.Popen([BIN] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stream = p.stderr if "serve" in args else p.stdout
    line = stream.readline()
    assert marker in line, f"{args}: {line!r}"
    addr = line.split(marker)[1].strip().split()[0].rstrip("/").replace("http://", "")
    return p, addr


def connect(addr, timeout=10):
    host, port = addr.rsplit(":", 1)
    return socket.create_connection((host, int(port)), timeout=timeout)


def http(addr, raw, timeout=10):
    """The status code, or 0 if the server closed the connection without one (it refuses
    connections beyond its cap at once, and may reset them)."""
    s = connect(addr, timeout)
    data = b""
    try:
        s.sendall(raw.encode())
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    except ConnectionResetError:
        pass
    s.close()
    return int(data.split()[1]) if data else 0


def obs_line(t):
    y = 150 + (t * 7) % 150
    pipes = [{"x": 288 - (t * 4) % 144 - k * 144 + 144, "gap_top": 100 + 10 * ((t // 36 + k) % 8),
              "gap_bottom": 200 + 10 * ((t // 36 + k) % 8)} for k in range(2)]
    return json.dumps({"type": "obs", "bird": {"x": 57, "y": y}, "pipes": pipes, "ground_y": 404.48}) + "\n"


def serve_probes():
    p, addr = start(["serve", "--tcp", "127.0.0.1:0", "--budget-samples", "16"], "listening on ")
    try:
        silent = connect(addr)
        half = connect(addr)
        half.sendall(b'{"type":"hel')
        work = connect(addr, timeout=5)
        f = work.makefile("rw")
        start_t = time.time()
        for line in ['{"type":"hello","version":2}\n', '{"type":"reset","seed":1}\n', obs_line(0)]:
            f.write(line)
            f.flush()
            reply = json.loads(f.readline())
            assert reply["type"] in ("hello", "ready", "action"), reply
        assert time.time() - start_t < 5, "a working client waited on the silent ones"
        # A burst beyond the session cap: the extra ones get one error line, then the
        # server still serves a new client.
        burst = [connect(addr) for _ in range(40)]
        time.sleep(0.5)
        busy = 0
        for s in burst:
            s.settimeout(2)
            try:
                if b"server busy" in s.recv(4096):
                    busy += 1
            except socket.timeout:
                pass
        assert busy >= 40 - 16, f"only {busy} of the burst were told the server is busy"
        for s in burst + [silent, half, work]:
            s.close()
        time.sleep(0.5)
        again = connect(addr, timeout=5).makefile("rw")
        again.write('{"type":"hello"}\n')
        again.flush()
        assert json.loads(again.readline())["type"] == "hello"
        assert p.poll() is None, "the server died"
        print("serve: silent, half-line and burst clients do not block others: ok")
    finally:
        p.kill()


def cpu_seconds(pid):
    """The process's user + system CPU time so far, from /proc (None where there is no /proc)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def session_length_run(frames=15000, window=1500):
    """Plays one session of `frames` frames through `serve --stdio` and returns the cost of each
    window of `window` frames: the server's CPU seconds (wall-clock seconds where there is no
    /proc). CPU time does not count the frames the OS gave the server's core to another
    process, so a busy machine barely moves it."""
    import threading
    lines = ['{"type":"hello","version":1}\n', '{"type":"reset","seed":1}\n']
    lines += [obs_line(t) for t in range(frames)]
    p = subprocess.Popen([BIN, "serve", "--stdio", "--budget-samples", "64"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    feeder = threading.Thread(target=lambda: (p.stdin.write("".join(lines)), p.stdin.close()))
    feeder.start()
    actions, marks = 0, []
    for line in p.stdout:
        if '"type":"action"' in line:
            actions += 1
            if actions % window == 0:
                cpu = cpu_seconds(p.pid)
                marks.append(cpu if cpu is not None else time.perf_counter())
    feeder.join()
    p.wait()
    assert actions == frames, actions
    return [b - a for a, b in zip(marks, marks[1:])]


def session_length_probe():
    """One session of 15,000 frames: the frames late in it must not cost more than early ones
    (every per-session history is bounded). The windows compared lie past the observer's
    1024-frame history, so they compare steady states."""
    def ratio():
        # Windows 2-4 (frames 3,000-7,500) against windows 7-9 (frames 10,500-15,000), fastest
        # of each: a pause cancels, while a growing per-frame cost slows every late window.
        windows = session_length_run()
        return min(windows[-3:]) / min(windows[1:4])
    first = ratio()
    # A cost that grows with the session's length fails every time; a machine that was busy
    # for a whole late stretch fails once. So a failure is played again before it counts.
    late = first if first <= 1.5 else ratio()
    assert late <= 1.5, f"late frames cost {first:.2f}x and then {late:.2f}x the early ones"
    print(f"serve: frames 10,500-15,000 of a session cost {late:.2f}x frames 3,000-7,500 "
          "(server CPU time, fastest window of 1,500 each, <= 1.5): ok")


def watch_probes():
    p, addr = start(["watch", "--agent", "pb-uniform", "--port", "0", "--humans", "/tmp/adv-humans.jsonl"],
                    "open ")
    try:
        ok = f"GET /config HTTP/1.1\r\nHost: {addr}\r\n\r\n"
        assert http(addr, ok) == 200
        # 200 connections at once: beyond the cap they get 503, and afterwards all is well.
        burst = [connect(addr) for _ in range(200)]
        time.sleep(0.5)
        assert http(addr, ok) in (0, 200, 503)
        for s in burst:
            s.close()
        deadline = time.time() + 15
        while http(addr, ok) != 200:
            assert time.time() < deadline, "the server did not recover from the burst"
            time.sleep(0.2)
        # Slowloris: one byte a second never finishes a head; others are served meanwhile and
        # the trickler is cut off within the head deadline.
        slow = connect(addr, timeout=30)
        t0 = time.time()
        cut = False
        for b in b"GET / HTTP/1.1\r\nX: " + b"a" * 40:
            try:
                slow.sendall(bytes([b]))
            except OSError:
                cut = True
                break
            assert http(addr, ok) == 200
            time.sleep(1)
            if time.time() - t0 > 14:
                break
        try:
            cut = cut or slow.recv(100) is not None
        except OSError:
            cut = True
        assert cut and time.time() - t0 < 16, "the trickling client was not cut off"
        # Foreign pages.
        port = addr.rsplit(":", 1)[1]
        body = '{"session":"none","cmd":"flap"}'
        post = "POST /control HTTP/1.1\r\nHost: {}\r\n{}Content-Length: {}\r\n\r\n{}"
        assert http(addr, post.format(f"evil.example:{port}", "", len(body), body)) == 403
        assert http(addr, post.format(addr, "Origin: http://evil.example\r\n", len(body), body)) == 403
        assert http(addr, post.format(addr, f"Origin: http://{addr}\r\n", len(body), body)) == 404
        assert p.poll() is None, "the server died"
        print("watch: burst, slowloris and foreign Host/Origin: ok")
    finally:
        p.kill()


serve_probes()
session_length_probe()
watch_probes()
print("adversarial probes passed")
