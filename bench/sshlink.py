"""A real SSH link on this machine: OpenSSH's server on 127.0.0.1, reached through a relay that
makes the link slow (10 Mbit/s, 40 ms round trip by default).

Used by ``bench/ssh.py`` and the end-to-end test ``tests/test_ssh.py``. The server gets a
throw-away host key and user key in a temporary folder, a high port, and is stopped with the
``SshLink`` (a context manager). The relay passes bytes both ways; each direction is one
bottleneck of ``mbit`` Mbit/s (chunks leave in turn, each after its own transmission time) and
``rtt_ms / 2`` of delay, with a bounded queue (``queue_kib``): when it is full the relay stops
reading, so that TCP pushes back on the sender, as a real slow link does.
"""

from __future__ import annotations

import collections
import os
import shutil
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path

SSHD = shutil.which("sshd") or ("/usr/sbin/sshd" if Path("/usr/sbin/sshd").exists() else None)
SSH = shutil.which("ssh")
SSH_KEYGEN = shutil.which("ssh-keygen")


def missing() -> str | None:
    """Why an SSH link cannot be made here (None: it can)."""
    for name, path in (("sshd", SSHD), ("ssh", SSH), ("ssh-keygen", SSH_KEYGEN)):
        if path is None:
            return f"{name} is not installed (Debian: openssh-server, openssh-client)"
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Direction(threading.Thread):
    """One way of the relay: read, queue with a departure time, deliver after the delay."""

    def __init__(self, src: socket.socket, dst: socket.socket, link: Relay) -> None:
        super().__init__(daemon=True)
        self.src, self.dst, self.link = src, dst, link
        self.queue: collections.deque[tuple[float, bytes]] = collections.deque()
        self.queued = 0
        self.cond = threading.Condition()
        self.free_at = 0.0  # when the bottleneck has sent what it has
        self.closed = False
        self.writer = threading.Thread(target=self._deliver, daemon=True)

    def run(self) -> None:
        self.writer.start()
        limit = self.link.queue_kib * 1024
        while True:
            with self.cond:
                while self.queued > limit and not self.closed:
                    self.cond.wait()
            try:
                data = self.src.recv(16384)
            except OSError:
                data = b""
            now = time.monotonic()
            with self.cond:
                if not data:
                    self.closed = True
                    self.cond.notify_all()
                    return
                start = max(now, self.free_at)
                self.free_at = start + len(data) * 8 / (self.link.mbit * 1e6)
                self.queue.append((self.free_at + self.link.rtt_ms / 2000, data))
                self.queued += len(data)
                self.cond.notify_all()

    def _deliver(self) -> None:
        while True:
            with self.cond:
                while not self.queue and not self.closed:
                    self.cond.wait()
                if not self.queue:
                    break
                due, data = self.queue[0]
            wait = due - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            try:
                self.dst.sendall(data)
            except OSError:
                break
            with self.cond:
                self.queue.popleft()
                self.queued -= len(data)
                self.cond.notify_all()
        try:
            self.dst.shutdown(socket.SHUT_WR)
        except OSError:
            pass


class Relay:
    """A TCP relay on 127.0.0.1 to ``target_port`` that slows every connection."""

    def __init__(
        self, target_port: int, mbit: float = 10.0, rtt_ms: float = 40.0, queue_kib: int = 128
    ) -> None:
        self.target_port = target_port
        self.mbit, self.rtt_ms, self.queue_kib = mbit, rtt_ms, queue_kib
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self._stop = False
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while not self._stop:
            try:
                client, _ = self.sock.accept()
            except OSError:
                return
            server = socket.create_connection(("127.0.0.1", self.target_port))
            for s in (client, server):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            _Direction(client, server, self).start()
            _Direction(server, client, self).start()

    def close(self) -> None:
        self._stop = True
        self.sock.close()


class SshLink:
    """sshd on a high port of 127.0.0.1 with throw-away keys, and a slow relay in front."""

    def __init__(self, mbit: float = 10.0, rtt_ms: float = 40.0, queue_kib: int = 128) -> None:
        why = missing()
        if why:
            raise RuntimeError(why)
        self.dir = Path(tempfile.mkdtemp(prefix="tuilabel-ssh-"))
        os.chmod(self.dir, 0o700)
        self.port = _free_port()
        for name in ("host_key", "client_key"):
            subprocess.run(
                [SSH_KEYGEN, "-q", "-t", "ed25519", "-N", "", "-f", str(self.dir / name)],
                check=True,
            )
        shutil.copy(self.dir / "client_key.pub", self.dir / "authorized_keys")
        os.chmod(self.dir / "authorized_keys", 0o600)
        config = self.dir / "sshd_config"
        config.write_text(
            f"Port {self.port}\nListenAddress 127.0.0.1\nHostKey {self.dir / 'host_key'}\n"
            f"AuthorizedKeysFile {self.dir / 'authorized_keys'}\nPidFile {self.dir / 'sshd.pid'}\n"
            "PasswordAuthentication no\nKbdInteractiveAuthentication no\nUsePAM no\n"
            "StrictModes no\nPermitRootLogin prohibit-password\nLogLevel ERROR\n"
            "PrintMotd no\nPrintLastLog no\nAcceptEnv LANG LC_*\n"
        )
        if os.geteuid() == 0:
            Path("/run/sshd").mkdir(parents=True, exist_ok=True)  # privilege separation
        self.log = open(self.dir / "sshd.log", "w")  # noqa: SIM115 (closed in close())
        self.sshd = subprocess.Popen(
            [SSHD, "-D", "-e", "-f", str(config)], stdout=self.log, stderr=subprocess.STDOUT
        )
        self._wait_listening()
        self.relay = Relay(self.port, mbit, rtt_ms, queue_kib)
        self.user = os.environ.get("USER") or __import__("getpass").getuser()

    def _wait_listening(self, timeout: float = 10.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.sshd.poll() is not None:
                raise RuntimeError(f"sshd exited: {(self.dir / 'sshd.log').read_text()}")
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=0.2).close()
                return
            except OSError:
                time.sleep(0.05)
        raise RuntimeError("sshd did not start listening")

    def command(self, remote: str, compress: bool) -> list[str]:
        """``ssh -tt`` through the relay, running ``remote`` in a pty on the server."""
        cmd = [
            SSH,
            "-tt",
            "-p",
            str(self.relay.port),
            "-i",
            str(self.dir / "client_key"),
            "-o",
            "StrictHostKeyChecking=no",
            "-o",
            "UserKnownHostsFile=/dev/null",
            "-o",
            "LogLevel=ERROR",
            "-o",
            "BatchMode=yes",
        ]
        if compress:
            cmd.append("-C")
        return [*cmd, f"{self.user}@127.0.0.1", remote]

    def close(self) -> None:
        self.relay.close()
        self.sshd.terminate()
        try:
            self.sshd.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.sshd.kill()
        self.log.close()
        shutil.rmtree(self.dir, ignore_errors=True)

    def __enter__(self) -> SshLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
