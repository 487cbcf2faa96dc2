"""A plain ``uvicorn service.app:app`` logs each request once (the app's JSON line), and Ctrl-C
(SIGINT to its whole process group, as a terminal sends it) stops the web process and its worker
processes cleanly: no traceback, no leaked semaphores."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.request

from tests.live_server import ROOT, free_port


def test_one_log_line_per_request_and_ctrl_c_stops_the_server_and_its_workers_quietly():
    port = free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "service.app:app", "--port", str(port)], cwd=ROOT, start_new_session=True, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True,
        env={**os.environ, "BACKHOE_LOG_LEVEL": "info", "BACKHOE_WARM_UP": "0"})
    try:
        url = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 60
        while True:
            try:
                urllib.request.urlopen(url + "/healthz", timeout=1)
                break
            except OSError:
                assert time.monotonic() < deadline and server.poll() is None, "no start"
                time.sleep(0.2)
        body = json.dumps({"plan": {"scenario": "paper-digging", "sample_time": 0.02},
                           "controller": {"kind": "none"}}).encode()
        request = urllib.request.Request(url + "/simulate", data=body, method="POST",
                                         headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=60) as response:  # a worker process runs it
            assert response.status == 200
        os.killpg(server.pid, signal.SIGINT)
        output, _ = server.communicate(timeout=30)
    finally:
        if server.poll() is None:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait()
    assert server.returncode == 0, output
    assert "Traceback" not in output and "leaked" not in output, output
    assert "Finished server process" in output
    simulate_lines = [line for line in output.splitlines() if "/simulate" in line]
    assert len(simulate_lines) == 1 and json.loads(simulate_lines[0])["status"] == 200, output
