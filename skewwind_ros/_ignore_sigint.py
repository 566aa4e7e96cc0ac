"""Imported first by the study engine's forkserver (``studies.engine.FORKSERVER_PRELOAD``): SIGINT ignored
from here on in that server and in the workers forked from it (multiprocessing's forkserver restores, in each
child, the handlers it found after its preload). A Ctrl-C at the terminal reaches the whole foreground
process group; the client alone handles it (it writes what is done and closes the cluster). A module of its
own, outside ``studies``, so that its import is the first few milliseconds of the server's start.
"""

import signal

signal.signal(signal.SIGINT, signal.SIG_IGN)
