"""``python tests/monitor_viewers.py URL COUNT SECONDS``: COUNT WebSocket viewers of a monitor.

Real clients in a process of their own, at the lowest CPU priority: they
stand for viewers at other desks, so on this machine they must not take the
cores from the controller that is measured. Each counts the states it gets;
all stop after SECONDS or when stdin closes, and print the counts as JSON.
"""

from __future__ import annotations

import asyncio
import json
import os
import sys
import time

import aiohttp


async def viewer(session, url: str, until: float, counts: list[int], index: int, done) -> None:
    async with session.ws_connect(url) as ws:
        while not done.is_set() and time.monotonic() < until:
            try:
                message = await ws.receive(timeout=0.2)
            except TimeoutError:
                continue
            if message.type != aiohttp.WSMsgType.TEXT:
                return
            counts[index] += 1


async def main(url: str, count: int, seconds: float) -> list[int]:
    counts = [0] * count
    done = asyncio.Event()
    loop = asyncio.get_running_loop()
    loop.add_reader(sys.stdin, lambda: done.set() if not sys.stdin.read(1) else None)
    until = time.monotonic() + seconds
    async with aiohttp.ClientSession() as session:
        await asyncio.gather(*(viewer(session, url, until, counts, i, done)
                               for i in range(count)))
    return counts


if __name__ == "__main__":
    os.nice(19)
    target, number, limit = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    print("connecting", flush=True)
    print(json.dumps(asyncio.run(main(target.replace("http", "ws", 1) + "stream", number,
                                      limit))), flush=True)
