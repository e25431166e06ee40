"""Long computations on a worker thread, with progress and cancellation.

The work function gets a ``progress(fraction, text)`` callable; once the job is
cancelled, the next call raises :class:`Cancelled`, so the work stops at its next
progress point and its result is never used. The work must not touch Blender data:
it gets arrays read beforehand, and the caller writes the result on the main thread.
"""

import threading


class Cancelled(Exception):
    """Raised inside a job's work when the user cancelled it."""


class Job:
    """``work(progress) -> result`` run on a daemon thread (:meth:`start`) or here (:meth:`run`)."""

    def __init__(self, work):
        self._work = work
        self._cancel = threading.Event()
        self._thread = None
        self.fraction, self.text = 0.0, ""
        self.result, self.error, self.cancelled = None, None, False

    def progress(self, fraction, text=""):
        if self._cancel.is_set():
            raise Cancelled()
        self.fraction, self.text = float(fraction), str(text)

    def _run(self):
        try:
            self.result = self._work(self.progress)
        except Cancelled:
            self.cancelled = True
        except Exception as error:  # handed to the main thread, which reports it
            self.error = error

    def start(self):
        self._thread = threading.Thread(target=self._run, name="directional-job", daemon=True)
        self._thread.start()
        return self

    def run(self):
        """Run the work on this thread; returns its result (exceptions propagate)."""
        return self._work(self.progress)

    def cancel(self):
        self._cancel.set()

    def wait(self, timeout=None):
        if self._thread is not None:
            self._thread.join(timeout)

    @property
    def done(self):
        return self._thread is not None and not self._thread.is_alive()
