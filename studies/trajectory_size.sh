#!/bin/sh
# Size of roughjam jam --trajectory files at N = 128 (docs/drawing.md); run in an empty folder.
set -e
for args in "--n 10 --mu 1" "--n 10000 --mu 1"; do
  /usr/bin/time -f "%e s  no trajectory  $args" roughjam jam --N 128 $args --eps 0.1 --seed 0 > /dev/null
  for k in 100 1; do
    f=traj_$(echo $args | tr -d ' -')_every$k.gsd
    /usr/bin/time -f "%e s  every $k  $args" \
      roughjam jam --N 128 $args --eps 0.1 --seed 0 --trajectory $f --every $k | grep steps
    python -c "import gsd.hoomd, os; n = len(gsd.hoomd.open('$f')); s = os.path.getsize('$f'); \
print('$f', n, 'frames', s, 'bytes', s // n, 'per frame')"
  done
done
