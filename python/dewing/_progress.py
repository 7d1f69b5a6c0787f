"""Progress reporting of long runs (shared by the structural and flow time steppers)."""

from typing import Callable


class StepProgress:
    """Progress of a run of ``total`` steps: a tqdm bar when tqdm is installed, else a printed
    line every 10 % (``describe()`` gives its text). Does nothing unless ``enabled``."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.bar = total, bool(enabled), None
        if self.enabled:
            try:
                from tqdm.auto import tqdm

                self.bar = tqdm(total=total, unit="step")
            except ImportError:
                self.bar = None

    @property
    def window(self) -> int:
        """Steps between printed lines (the recent steps a line may average over)."""
        return max(1, self.total // 10)

    def step_done(self, done: int, describe: Callable[[], str]):
        """Report that ``done`` of the steps are complete."""
        if self.bar is not None:
            self.bar.update(1)
        elif self.enabled and self.total >= 10 and done % self.window == 0:
            print(f"  {describe()} ({100 * done / self.total:.0f} %)", flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()
