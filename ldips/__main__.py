"""`python -m ldips`: the same as the `ldips` command."""

from ldips.cli import main

if __name__ == "__main__":
    main(prog_name="ldips")
