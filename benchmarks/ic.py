"""Time to build the standard disk (SPEC §10) at N = 1e5 and 1e6; run by hand."""

import time

from protodisk import ic


def main() -> None:
    for n in (100_000, 1_000_000):
        start = time.perf_counter()
        ic.disk(ic.Star(), ic.Disk(), [ic.Planet()], n_particles=n, seed=1)
        print(f"N = {n:>9}: {time.perf_counter() - start:.2f} s")


if __name__ == "__main__":
    main()
