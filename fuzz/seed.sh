#!/usr/bin/env bash
# Seed corpora for the fuzz targets from ../shared/data (the heads of real files: a reader must
# handle a file cut anywhere), the bundled samples, and two small sessions.
set -euo pipefail
cd "$(dirname "$0")"
D=../../shared/data
mkdir -p seeds/{c3d,bvh,asf,amc,trc,session}
i=0; for f in $D/c3d/sample26/*.c3d $D/c3d/markersets/*.c3d ../assets/samples/*.c3d; do i=$((i+1)); head -c 12288 "$f" > seeds/c3d/s$i.c3d; done
# force plates of types 1 and 4 (none of the real files has them): seed_files/make_force_plates.py made them
cp seed_files/fp1.c3d seed_files/fp4.c3d seeds/c3d/
i=0; for f in $D/bvh/bandai/*.bvh; do i=$((i+1)); head -c 8192 "$f" > seeds/bvh/s$i.bvh; done
cp ../assets/samples/02.asf seeds/asf/; cp "$(ls $D/cmu/01/*.asf | head -1)" seeds/asf/01.asf
head -c 8192 ../assets/samples/02_01.amc > seeds/amc/a.amc; head -c 8192 $D/cmu/01/01_01.amc > seeds/amc/b.amc
head -c 8192 ../../shared/bench/cmu-shared/01_01_occ10.in.trc > seeds/trc/a.trc
python3 make_session_seeds.py
