"""The walks' progress bar (tqdm), shown on request."""

from tqdm import tqdm


def progress_bar(progress: bool, n: int) -> tqdm | None:
    """A tqdm bar over n communication steps if progress, else None."""
    if not progress:
        return None
    return tqdm(total=n, unit="step", unit_scale=True, desc="walk", leave=False)
