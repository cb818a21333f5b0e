"""The live, read-only monitoring web page of the cell.

A controller (the window, ``replay``, ``step``) publishes its state as JSON
datagrams on a local UNIX socket (:mod:`.channel`), never waiting for the
reader; the monitor (:mod:`.server`, its own process) keeps the latest state
and streams it to the browsers over WebSocket. No endpoint changes anything.
"""
