"""The README's picture of a replayed run in the Rerun viewer (docs/img/rerun_replay.png).

Starts the real viewer (PyPI rerun-sdk, same version as the crate) headless on lavapipe,
bound to 127.0.0.1; streams a log into it with `powder replay --connect`; waits for the
viewer's start-up notifications to fade; asks it for a screenshot over gRPC. Run by
scripts/rerun_screenshot.sh, which makes the log.

    python3 scripts/rerun_screenshot.py LOG.mcap OUT.png [--at T]
"""

import socket
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main():
    log, out = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
    extra = sys.argv[3:]
    port = free_port()
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    viewer = subprocess.Popen(["rerun", "--headless", "--bind", "127.0.0.1", "--port", str(port),
                               "--window-size", "1280x720", "--hide-welcome-screen"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.time() > deadline or viewer.poll() is not None:
                    sys.exit("rerun_screenshot: the viewer did not start")
                time.sleep(0.2)
        subprocess.run([str(REPO / "target" / "release" / "powder"), "replay", str(log),
                        "--connect", url, "--speed", "max", *extra], check=True)
        # The viewer's start-up notifications fade after a few seconds.
        time.sleep(12)
        from rerun.experimental import ViewerClient

        ViewerClient(url).save_screenshot(str(out))
        for _ in range(100):
            if out.exists() and out.stat().st_size > 0:
                break
            time.sleep(0.2)
    finally:
        viewer.terminate()
        viewer.wait(timeout=30)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
