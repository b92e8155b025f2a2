"""`python -m dagc COMMAND ...`: the same as the `dagc` console script."""
from .cli import run

if __name__ == "__main__":
    run()
