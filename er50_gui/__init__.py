"""The operator's window: Tk views over display-free controllers.

``controllers/`` holds the logic and never imports tkinter, so it runs and is
tested without a display; ``views/`` only draws, one panel per module, laid
out by ``views/window.py``. ``python main.py`` (no arguments) or
``python -m er50_gui [--robot R] [--output O] [--path CSV] [--state-file F]
[--monitor [PORT]]`` opens the window.
"""
