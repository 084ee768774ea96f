"""Interior-gap RMSE per held-out person, from the per-take rows of an eval report's CSV (each take's RMSE
weighted by its interior entries, as the report pools them). Run from the repository root:
    python3 tools/by_person.py docs/accuracy.csv
It prints a markdown table per person: the long-gap levels, seeded PCA, seeded PCA with bone projection, and
the width-1.5 held-out network and `auto` with it, each with its ratio to the best of the two classical fills.
    python3 tools/by_person.py --runs CMU02.csv HDM05DG.csv [COLUMN ...]
does the same for two reports of one person each (CMU 02, then HDM05 dg), over the columns named (every
column, if none is), and adds the two people pooled, as a report of both would pool them.
"""
import collections
import csv
import math
import sys

LONG = ['continuous:500', 'continuous:1000', 'continuous:1500', 'continuous:2000', 'occlusion:10', 'occlusion:20']
PEOPLE = {'CMU 02': 'cmu/02/', 'HDM05 dg': 'hdm05/dg/'}
NET = 'assets/lso/rgn_tpr_plus_wide_30k'
COLUMNS = ['pca-seeded', 'pca-seeded+bones', f'rgn-tpr@{NET}', f'auto:learned={NET}']


def pooled(path):
    acc = collections.defaultdict(lambda: [0.0, 0])
    takes = collections.defaultdict(set)
    for r in csv.DictReader(open(path)):
        person = next((p for p, prefix in PEOPLE.items() if r['take'].startswith(prefix)), None)
        if person is None or r['rmse_cm'] == 'NaN':
            continue
        n = int(r['entries']) - int(r['edge_entries'])
        a = acc[(person, r['protocol'], r['method'])]
        a[0] += float(r['rmse_cm']) ** 2 * n
        a[1] += n
        takes[person].add(r['take'])
    return {k: math.sqrt(s / n) for k, (s, n) in acc.items() if n}, takes


def runs(paths, shown=()):
    """pooled() over reports of one person each, in the order of PEOPLE, with the two people pooled too."""
    if len(paths) != len(PEOPLE):
        sys.exit(f'--runs needs {len(PEOPLE)} reports, one per person in this order: {", ".join(PEOPLE)}')
    acc = collections.defaultdict(lambda: [0.0, 0])
    takes = collections.defaultdict(set)
    for person, path in zip(PEOPLE, paths):
        rows = list(csv.DictReader(open(path)))
        # the takes say whose they are (CMU 02's are 02_NN.amc, HDM05 dg's HDM_dg_*.amc)
        own = {'CMU 02': '02_', 'HDM05 dg': 'HDM_dg_'}[person]
        if not all(r['take'].startswith(own) for r in rows):
            sys.exit(f'{path}: not every take is {person}\'s; give the reports in this order: {", ".join(PEOPLE)}')
        for r in rows:
            if r['rmse_cm'] == 'NaN':
                continue
            n = int(r['entries']) - int(r['edge_entries'])
            for who in [person, 'both']:
                a = acc[(who, r['protocol'], r['method'])]
                a[0] += float(r['rmse_cm']) ** 2 * n
                a[1] += n
                takes[who].add((person, r['take']))
    rmse = {k: math.sqrt(s / n) for k, (s, n) in acc.items() if n}
    columns = list(shown) or list(dict.fromkeys(m for (_, _, m) in rmse))
    for who in list(PEOPLE) + ['both']:
        print_table(rmse, who, len(takes[who]), columns)


def print_table(rmse, who, takes, columns):
    """One person's (or `both`'s) markdown table of the long-gap levels over `columns`."""
    print(f'\n{who} ({takes} takes): RMSE in cm, and in brackets over the lower of seeded PCA '
          f'and seeded PCA with bone projection\n')
    print('| level | ' + ' | '.join(columns) + ' |')
    print('|---' * (len(columns) + 1) + '|')
    for lv in LONG:
        best = min(rmse[(who, lv, c)] for c in COLUMNS[:2])
        cells = [f'{rmse[(who, lv, c)]:.3f} ({rmse[(who, lv, c)] / best:.2f} ×)' for c in columns]
        print(f'| {lv} | ' + ' | '.join(cells) + ' |')


def main(path):
    rmse, takes = pooled(path)
    for person in PEOPLE:
        print_table(rmse, person, len(takes[person]), COLUMNS)


if __name__ == '__main__':
    if sys.argv[1:2] == ['--runs']:
        runs(sys.argv[2:4], sys.argv[4:])
    else:
        main(sys.argv[1] if sys.argv[1:] else 'docs/accuracy.csv')
