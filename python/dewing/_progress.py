"""Progress reporting of long runs (every run loop's, fed from the C++ loop's throttled
callback)."""

from typing import Callable


class StepProgress:
    """Progress of a run of ``total`` steps: a tqdm bar when tqdm is installed, else a printed
    line at each 10 % passed (``describe()`` gives its text). Does nothing unless ``enabled``."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.bar = total, bool(enabled), None
        self._printed = 0
        if self.enabled:
            try:
                from tqdm.auto import tqdm

                self.bar = tqdm(total=total, unit="step")
            except ImportError:
                self.bar = None

    def update(self, done: int, describe: Callable[[], str]):
        """Report that ``done`` of the steps are complete."""
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
            self.bar.set_postfix_str(describe(), refresh=False)
        elif self.total >= 10:
            tenth = (10 * done) // self.total
            if tenth > self._printed:
                self._printed = tenth
                print(f"  {describe()} ({100 * done / self.total:.0f} %)", flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()
