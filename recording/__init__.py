"""Recordings of executed motions as MCAP files in ROS 2 encodings (Lichtblick, Foxglove, rosbags).

:class:`~recording.recorder.Recorder` observes an output (``output.observe``)
and a run (events, status) and writes the file; :mod:`recording.summary`
reads one back for ``python main.py record show``; :mod:`recording.files`
decides which paths may be written.
"""
