#!/usr/bin/env python3
"""End-to-end check of `pbbot watch` in headless Chromium, over raw WebDriver (no selenium).

Loads the page as a human player, presses space, and checks that the canvas changed, the
stream is live and the score/frame counter advances. Saves a screenshot for people to look at.
Usage: viewer_e2e.py PBBOT_BINARY SCREENSHOT.png
"""
import base64
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def call(base, method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=60) as r:
        return json.loads(r.read().decode() or "{}")


def wait_http(url, timeout=30):
    end = time.time() + timeout
    while time.time() < end:
        try:
            urllib.request.urlopen(url, timeout=2)
            return
        except Exception:
            time.sleep(0.2)
    raise SystemExit(f"not reachable: {url}")


def main():
    binary, shot = sys.argv[1], sys.argv[2]
    work = tempfile.mkdtemp()
    humans = os.path.join(work, "humans.jsonl")
    port, dport = free_port(), free_port()
    server = subprocess.Popen([binary, "watch", "--agent", "human", "--port", str(port), "--humans", humans],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    driver_bin = shutil.which("chromedriver") or "/usr/bin/chromedriver"
    driver = subprocess.Popen([driver_bin, f"--port={dport}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        page = f"http://127.0.0.1:{port}/"
        wait_http(page + "config")
        base = f"http://127.0.0.1:{dport}"
        wait_http(base + "/status")
        chrome = shutil.which("chromium") or "/usr/bin/chromium"
        caps = {"capabilities": {"alwaysMatch": {"browserName": "chrome", "goog:chromeOptions": {
            "binary": chrome, "args": ["--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1100,800"]}}}}
        sid = call(base, "POST", "/session", caps)["value"]["sessionId"]
        s = f"/session/{sid}"
        call(base, "POST", s + "/url", {"url": page})

        def js(script):
            return call(base, "POST", s + "/execute/sync", {"script": script, "args": []})["value"]

        canvas_hash = "return document.getElementById('game').toDataURL().length + ':' + document.getElementById('game').toDataURL().slice(-400);"
        end = time.time() + 20
        while time.time() < end and "live" not in js("return document.getElementById('live').textContent;"):
            time.sleep(0.2)
        live = js("return document.getElementById('live').textContent;")
        assert "live" in live, f"stream not live: {live!r}"
        time.sleep(0.5)
        before = js(canvas_hash)
        frame_before = js("return document.getElementById('gameinfo').textContent;")
        # Press space a few times (WebDriver actions API), as a player would.
        for _ in range(3):
            call(base, "POST", s + "/actions", {"actions": [{"type": "key", "id": "kb", "actions": [
                {"type": "keyDown", "value": " "}, {"type": "keyUp", "value": " "}]}]})
            time.sleep(0.35)
        after = js(canvas_hash)
        frame_after = js("return document.getElementById('gameinfo').textContent;")
        png = base64.b64decode(call(base, "GET", s + "/screenshot")["value"])
        with open(shot, "wb") as f:
            f.write(png)
        assert before != after, "the canvas did not change"
        assert frame_before != frame_after, f"frame counter stuck: {frame_after!r}"
        # Wait for a game with our flaps to end and be recorded. (On a slow machine the first
        # game can end before the keys arrive; then the first press starts the next game.)
        def flapped_games():
            if not os.path.exists(humans):
                return []
            with open(humans) as f:
                games = [json.loads(line) for line in f if line.strip()]
            return [g for g in games if "1" in g["actions"]]
        end = time.time() + 40
        while time.time() < end and not flapped_games():
            time.sleep(0.3)
        assert os.path.exists(humans), "no human result recorded"
        assert flapped_games(), "the key presses did not reach the game"
        line = flapped_games()[0]
        # Switch to a bot and check its thinking is shown: plans sampled and α in the panel.
        js("const a = document.getElementById('agent'); a.value = a.options[0].value; "
           "document.getElementById('restart').click(); return 1;")
        time.sleep(2.5)
        stats = js("return document.getElementById('stats').textContent;")
        assert "plans sampled" in stats and "survivor rate" in stats, stats
        png = base64.b64decode(call(base, "GET", s + "/screenshot")["value"])
        bot_shot = shot.replace(".png", "-bot.png")
        with open(bot_shot, "wb") as f:
            f.write(png)
        call(base, "DELETE", s)
        print(f"viewer e2e ok: canvas changed, stream live, {frame_after}; human game recorded "
              f"(score {line['score']}, {line['frames']} frames); bot panel live; screenshots {shot}, {bot_shot}")
    finally:
        driver.terminate()
        server.terminate()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
