"""A second host and a bad link for the remote-operation tests: a network
namespace joined to this one by a veth pair (the operator's machine), and a
userspace TCP proxy on the link that adds delay, loses segments and partitions
(this kernel has no `tc netem`).

Loss on TCP is a retransmission: the lost segment, and everything behind it
(in order), arrives one retransmission timeout late. A partition holds every
byte until it heals, as TCP does across an outage shorter than its timeouts."""
from __future__ import annotations

import asyncio
import random
import threading

from racecar.stack.netns import Host, netns_available, second_host  # noqa: F401 (the tests' names for them)

MIN_RTO_S = 0.2  # Linux's minimum TCP retransmission timeout (TCP_RTO_MIN, 200 ms)
CHUNK = 65536


class FaultProxy:
    """Listens on (host, port) and forwards every connection to `target`, each direction
    delayed by `delay` s, each read chunk lost with probability `loss` (then delivered a
    retransmission timeout late, with what follows it), and held while `partitioned`."""

    def __init__(self, listen: tuple[str, int], target: tuple[str, int], delay: float = 0.0, loss: float = 0.0,
                 seed: int = 0) -> None:
        self.listen, self.target = listen, target
        self.delay, self.loss = delay, loss
        self.random = random.Random(seed)
        self.lost = 0
        self.forwarded = 0
        self._loop = asyncio.new_event_loop()
        self._healed: asyncio.Event | None = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, name="fault-proxy", daemon=True)
        self._server: asyncio.base_events.Server | None = None

    # ------------------------------------------------------------ control
    def start(self) -> FaultProxy:
        self._thread.start()
        if not self._ready.wait(10.0):
            raise RuntimeError("the fault proxy did not start")
        return self

    def partition(self) -> None:
        self._loop.call_soon_threadsafe(self._healed.clear)

    def heal(self) -> None:
        self._loop.call_soon_threadsafe(self._healed.set)

    def stop(self) -> None:
        asyncio.run_coroutine_threadsafe(self._close(), self._loop).result(10.0)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10.0)

    async def _close(self) -> None:
        """Stop accepting, cancel every connection's pipes and wait for them to finish."""
        self._server.close()
        tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    # --------------------------------------------------------------- work
    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._healed = asyncio.Event()
        self._healed.set()
        self._server = self._loop.run_until_complete(asyncio.start_server(self._accept, *self.listen))
        self._ready.set()
        try:
            self._loop.run_forever()
        finally:
            self._loop.close()

    async def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            up_reader, up_writer = await asyncio.open_connection(*self.target)
        except OSError:
            writer.close()
            return
        await asyncio.gather(self._pipe(reader, up_writer), self._pipe(up_reader, writer), return_exceptions=True)

    async def _pipe(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        queue: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue()
        sender = asyncio.ensure_future(self._deliver(queue, writer))
        loop = asyncio.get_running_loop()
        due = 0.0
        try:
            while data := await reader.read(CHUNK):
                arrival = loop.time() + self.delay
                if self.loss and self.random.random() < self.loss:
                    self.lost += 1
                    arrival += MIN_RTO_S  # retransmitted; losses close together overlap, as TCP's do
                due = max(due, arrival)  # in order, as TCP delivers: what follows a loss waits for it
                queue.put_nowait((due, data))
        finally:
            queue.put_nowait((due, b""))
            await sender

    async def _deliver(self, queue: asyncio.Queue, writer: asyncio.StreamWriter) -> None:
        loop = asyncio.get_running_loop()
        try:
            while True:
                due, data = await queue.get()
                await asyncio.sleep(max(0.0, due - loop.time()))  # the link's delay itself
                await self._healed.wait()  # a partition holds everything until it heals
                if not data:
                    break
                writer.write(data)
                await writer.drain()
                self.forwarded += len(data)
        except (ConnectionError, OSError):
            pass
        finally:
            writer.close()
