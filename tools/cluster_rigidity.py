#!/usr/bin/env python3
"""How rigid each marker cluster of a template is in the files given, read by ezc3d (not our reader).

For every segment of the template and every pair of its markers, the distance between them over the frames
where both are seen; printed per segment is the pair whose distance varies most, as its 5th-95th percentile
spread and its whole range (mm). A rigid cluster keeps every distance: a spread of many millimetres is a
marker moving on its cluster, which no rigid segment can follow.

    python3 tools/cluster_rigidity.py assets/marker_sets/sample26-clusters.json ../shared/data/c3d/sample26/Walking_*.c3d
"""
import itertools
import json
import os
import sys

import ezc3d
import numpy as np


def bare(label):
    return label.split(':')[-1].strip()


def main(template, files):
    with open(template) as f:
        segments = [s for s in json.load(f)['segments'] if len(s['markers']) >= 3]
    print('| file | ' + ' | '.join(s['name'] for s in segments) + ' |')
    print('|---|' + '---|' * len(segments))
    for path in files:
        c = ezc3d.c3d(path)
        labels = [bare(l) for l in c['parameters']['POINT']['LABELS']['value']]
        points = c['data']['points'][:3]
        # a missing sample: NaN (ezc3d's reading of a negative residual), a negative residual, or all zeros
        residuals = c['data']['meta_points']['residuals'][0]
        seen = ~np.isnan(points).any(axis=0) & (residuals >= 0) & ~(points == 0).all(axis=0)
        cells = []
        for s in segments:
            worst = None
            for a, b in itertools.combinations([m for m in s['markers'] if m in labels], 2):
                i, j = labels.index(a), labels.index(b)
                both = seen[i] & seen[j]
                if both.sum() < 20:
                    continue
                d = np.linalg.norm(points[:, i, both] - points[:, j, both], axis=0)
                spread = np.percentile(d, 95) - np.percentile(d, 5)
                if worst is None or spread > worst[0]:
                    worst = (spread, d.max() - d.min(), a, b)
            cells.append('–' if worst is None else f'{worst[0]:.1f} / {worst[1]:.1f} ({worst[2]}–{worst[3]})')
        print(f'| {os.path.basename(path)} | ' + ' | '.join(cells) + ' |')


if __name__ == '__main__':
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2:])
