"""Recordings of executed motions as MCAP files in ROS 2 encodings (Lichtblick, Foxglove, rosbags).

:class:`~recording.recorder.Recorder` observes an output (``output.observe``)
and a run (events, status) and writes the file; :mod:`recording.summary`
reads one back for ``python main.py record show`` and :mod:`recording.repair`
rewrites one cut short for ``record repair``, both through
:mod:`recording.reading` (front to back, as far as the file is whole) within
the caps of :mod:`recording.bounds`; :mod:`recording.files` decides which paths
may be written.
"""
