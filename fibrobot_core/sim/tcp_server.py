"""Serve a simulated MCS unit over TCP (the controller's Ethernet interface is
TCP port 5000), bound to 127.0.0.1 only."""

from __future__ import annotations

import socket
import socketserver
import threading

from fibrobot_core.sim.mcs_simulator import McsSimulator, SimDisconnected


class _Handler(socketserver.StreamRequestHandler):
    def setup(self):
        super().setup()
        # answer each line at once, as the controller does, not after Nagle's wait
        self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def handle(self):
        sim: McsSimulator = self.server.simulator  # type: ignore[attr-defined]
        for line in self.rfile:
            try:
                reply = sim.handle(line)
            except SimDisconnected:
                return  # drop the connection
            if reply:
                self.wfile.write(reply)
                self.wfile.flush()


class McsTcpServer(socketserver.ThreadingTCPServer):
    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, simulator: McsSimulator, port: int = 0):
        super().__init__(("127.0.0.1", port), _Handler)
        self.simulator = simulator

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"socket://{host}:{port}"

    def start_in_thread(self) -> threading.Thread:
        thread = threading.Thread(target=self.serve_forever, name="mcs-sim-tcp", daemon=True)
        thread.start()
        return thread
