"""Lifecycle of a simulator that owns one private PyBullet client (the R3 car, the R2 lane world)."""
from __future__ import annotations

import pybullet
from pybullet_utils import bullet_client


class BulletSimulation:
    """Base class: ``_connect()`` opens a private ``BulletClient`` as ``self._p`` (so several
    simulators coexist in one process); ``close()``, leaving a ``with`` block or garbage collection
    disconnects it, once."""

    def _connect(self, connection_mode: int = pybullet.DIRECT):
        self._p = bullet_client.BulletClient(connection_mode=connection_mode)
        self._closed = False

    def _check_open(self):
        if self._closed:
            raise RuntimeError(f"{type(self).__name__} is closed")

    def close(self):
        if not getattr(self, "_closed", True):
            self._closed = True
            try:
                self._p.disconnect()
            except pybullet.error:
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
