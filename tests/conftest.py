"""Shared fixtures: a throw-away PostgreSQL server on loopback for the multi-worker tuning tests."""

import glob
import os
import re
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import pytest


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pg_bin() -> str | None:
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"))
    return os.path.dirname(found[-1]) if found else None


def _unavailable(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"PostgreSQL is required in CI: {reason}")
    pytest.skip(f"no PostgreSQL server can be reached: {reason}")


@pytest.fixture(scope="session")
def postgres_url():
    """``ERL_SB3_POSTGRES_URL`` if set, else a fresh server (Debian's postgresql package) started
    in a temporary folder on a free loopback port and stopped afterwards."""
    if os.environ.get("ERL_SB3_POSTGRES_URL"):
        yield os.environ["ERL_SB3_POSTGRES_URL"]
        return
    pytest.importorskip("psycopg", reason="psycopg is needed to talk to PostgreSQL")
    bin_dir = _pg_bin()
    if bin_dir is None:
        _unavailable("the postgresql package is not installed (apt-get install -y postgresql)")
    root = tempfile.mkdtemp(prefix="erl_sb3_pg_")
    data = os.path.join(root, "data")
    port = _free_port()
    as_user: list[str] = []
    if os.geteuid() == 0:  # PostgreSQL refuses to run as root
        shutil.chown(root, "postgres")
        as_user = ["runuser", "-u", "postgres", "--"]
    try:
        subprocess.run([*as_user, f"{bin_dir}/initdb", "-D", data, "-A", "trust", "-U", "postgres"],
                       check=True, capture_output=True)  # fmt: skip
        subprocess.run(
            [*as_user, f"{bin_dir}/pg_ctl", "-D", data, "-l", os.path.join(root, "log"), "-w", "start",
             "-o", f"-h 127.0.0.1 -p {port} -k {root}"],
            check=True, capture_output=True,
        )  # fmt: skip
    except (subprocess.CalledProcessError, OSError) as e:
        shutil.rmtree(root, ignore_errors=True)
        _unavailable(f"starting a server failed: {e}")
    url = f"postgresql://postgres@127.0.0.1:{port}/postgres"
    deadline = time.time() + 30
    import psycopg

    while True:
        try:
            psycopg.connect(url).close()
            break
        except psycopg.OperationalError:
            if time.time() > deadline:
                raise
            time.sleep(0.2)
    yield url
    subprocess.run([*as_user, f"{bin_dir}/pg_ctl", "-D", data, "-m", "fast", "stop"], capture_output=True)
    shutil.rmtree(root, ignore_errors=True)


@pytest.fixture(autouse=True, scope="session")
def sb3_log_dir(tmp_path_factory):
    """SB3's ``learn()`` without a logger writes to ``$SB3_LOGDIR``, else a new ``/tmp/SB3-<time>``
    folder per call: keep those inside pytest's temporary directory."""
    old = os.environ.get("SB3_LOGDIR")
    os.environ["SB3_LOGDIR"] = str(tmp_path_factory.mktemp("sb3_logs"))
    yield
    if old is None:
        os.environ.pop("SB3_LOGDIR")
    else:
        os.environ["SB3_LOGDIR"] = old


@pytest.fixture
def doc_blocks():
    """``blocks(page, section=None)``: the ```python blocks of a page of the docs (a path from the
    repository root, e.g. ``docs/guide/python.md`` or ``README.md``), or of its section headed
    ``section`` (up to the next heading of the same or a higher level)."""

    def blocks(page: str, section: str | None = None) -> list[str]:
        text = (Path(__file__).parent.parent / page).read_text()
        if section is not None:
            level = section.split(" ", 1)[0]
            body = text.split(f"\n{section}\n", 1)[1]
            text = re.split(rf"\n#{{1,{len(level)}}} ", body, maxsplit=1)[0]
        return re.findall(r"```python\n(.*?)```", text, flags=re.S)

    return blocks


def _ray(*args: str) -> subprocess.CompletedProcess:
    ray_cli = shutil.which("ray")
    if ray_cli is None:
        pytest.skip("the ray command is not installed (pip install 'erl-sb3[ray]')")
    return subprocess.run([ray_cli, *args], capture_output=True, text=True, timeout=180)


@pytest.fixture(scope="session")
def ray_cluster():
    """A real Ray cluster on loopback, made as on two machines: ``ray start --head``, then a second
    node process joined by address (one CPU each), with Ray's auth token made first (Ray 2.61
    refuses ``ray start`` without one; the driver and every node read ``~/.ray/auth_token``). The
    tests connect through ``RAY_ADDRESS``, as a user's driver does. Stopped afterwards."""
    ray = pytest.importorskip("ray")
    _ray("get-auth-token", "--generate")  # a no-op where one exists
    port, before = _free_port(), os.environ.get("RAY_ADDRESS")
    try:
        head = _ray("start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=1",
                    "--include-dashboard=false", "--disable-usage-stats")  # fmt: skip
        assert head.returncode == 0, head.stderr[-2000:]
        node = _ray("start", f"--address=127.0.0.1:{port}", "--node-ip-address=127.0.0.1", "--num-cpus=1",
                    "--disable-usage-stats")  # fmt: skip
        assert node.returncode == 0, node.stderr[-2000:]
        os.environ["RAY_ADDRESS"] = f"127.0.0.1:{port}"
        yield os.environ["RAY_ADDRESS"]
    finally:
        ray.shutdown()
        _ray("stop", "--force")
        if before is None:
            os.environ.pop("RAY_ADDRESS", None)
        else:
            os.environ["RAY_ADDRESS"] = before
