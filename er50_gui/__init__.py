"""The operator's window: a Tkinter view over display-free controllers.

Modules named ``tk_*`` build widgets and nothing else; every other module in
this package holds the logic and never imports tkinter, so it runs and is
tested without a display. ``python main.py`` (no arguments) or
``python -m er50_gui [--robot R] [--output O] [--state-file F]`` opens the window.
"""
