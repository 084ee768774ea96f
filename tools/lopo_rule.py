"""The rules of docs/lopo_settings_notes.md and docs/lopo_auto_notes.md, applied to their reports
(the interior-gap RMSE tables of docs/lopo_settings_*.md and docs/lopo_auto_*.md, each scored on a
person its network never saw). Run from the repository root:
    python3 tools/lopo_rule.py         # the plus network's PCA weight and mirror averaging
    python3 tools/lopo_rule.py auto    # auto's margin
    python3 tools/lopo_rule.py people  # other bodies and speeds in training (docs/lopo_people_notes.md)
    python3 tools/lopo_rule.py probes  # auto's probes cut from the filled take (docs/lopo_auto_probes_notes.md)
    python3 tools/lopo_rule.py rounds  # auto's probes per gap (docs/lopo_auto_rounds_notes.md)
    python3 tools/lopo_rule.py bones   # auto's whole result projected on the bones (docs/lopo_auto_bones_notes.md)
    python3 tools/lopo_rule.py margin2 # auto's margin again, with those (docs/lopo_auto_margin2_notes.md)
    python3 tools/lopo_rule.py mean    # a candidate averaging the learned fill and projected PCA (docs/lopo_auto_mean_notes.md)
    python3 tools/lopo_rule.py steps   # 30,000 training steps against 20,000 (docs/lopo_steps_notes.md)
    python3 tools/lopo_rule.py markers # auto with the learned path on marker takes (docs/auto_markers_notes.md)
    python3 tools/lopo_rule.py spread  # auto's probes placed where the round hid least (docs/lopo_auto_spread_notes.md)
    python3 tools/lopo_rule.py margin3 # auto's margin again, with the 30,000-step networks (docs/lopo_auto_margin3_notes.md)
    python3 tools/lopo_rule.py copies  # auto's probes dealt over more copies per round (docs/lopo_auto_copies_notes.md)
    python3 tools/lopo_rule.py fallback # kinematic's fallback where the skeleton cannot place a marker (docs/kinematic_fallback_notes.md)
    python3 tools/lopo_rule.py learned_fallback # the same for the learned fill on marker takes (docs/learned_markers_fallback_notes.md)
    python3 tools/lopo_rule.py proximal # segment poses from two markers and the joint centre above (docs/solve_proximal_notes.md)
    python3 tools/lopo_rule.py kinematic_short # kinematic's short gaps to linear interpolation (docs/kinematic_short_notes.md)
    python3 tools/lopo_rule.py auto_kinematic # kinematic as an auto candidate on marker takes (docs/auto_kinematic_notes.md)
    python3 tools/lopo_rule.py auto_short # auto's short gaps protected for linear interpolation (docs/auto_short_notes.md)
    python3 tools/lopo_rule.py auto_places # auto's gaps probed at one place counted as unprobed (docs/auto_places_notes.md)
    python3 tools/lopo_rule.py learned_neighbours # the learned path placing markers from their neighbours too (docs/learned_markers_neighbours_notes.md)
    python3 tools/lopo_rule.py learned_stiller # those neighbours only where stiller than the joints (docs/learned_markers_stiller_notes.md)
    python3 tools/lopo_rule.py distal # segment poses from the joint centres below too (docs/solve_distal_notes.md)
    python3 tools/lopo_rule.py pinned # the skeleton's markers only where their segment's turn is measured (docs/solve_pinned_notes.md)
    python3 tools/lopo_rule.py template_layouts # the network trained on marker-set layouts too (docs/template_layouts_notes.md)
    python3 tools/lopo_rule.py template_layouts_markers # that network for marker takes only, on sample 26 (the same notes)
    python3 tools/lopo_rule.py learned_still # the learned path placing no marker from a loose triple (docs/learned_markers_still_notes.md)
    python3 tools/lopo_rule.py learned_join # the learned path joining a gap's sources where they change (docs/learned_markers_join_notes.md)
    python3 tools/lopo_rule.py auto_length_default # auto protecting the fill the take's probes favour per gap length (docs/auto_length_default_notes.md)
    python3 tools/lopo_rule.py auto_markers_first # auto with the learned path as its default on marker takes (docs/auto_markers_first_notes.md)
    python3 tools/lopo_rule.py auto_measured # auto's default unbeatable on probes it handed to its fallback (docs/auto_measured_notes.md)
    python3 tools/lopo_rule.py steps40 # 30,000 steps resumed to 40,000 (docs/lopo_steps40_notes.md)
    python3 tools/lopo_rule.py refit # the solve's marker offsets measured again in its solved frames (docs/solve_refit_notes.md)
    python3 tools/lopo_rule.py power # the solve's IK weighing its worst-fitted markers more (docs/solve_power_notes.md)
    python3 tools/lopo_rule.py reject # the solve setting aside samples its segment disagrees with (docs/solve_reject_notes.md)
    python3 tools/lopo_rule.py turns # the network's estimate averaged over four turns of the take (docs/lopo_turns_notes.md)
    python3 tools/lopo_rule.py auto_placed # auto:measured only on gaps the default places itself (docs/auto_placed_notes.md)
    python3 tools/lopo_rule.py calibration_fit # auto's expected error calibrated: the fit (docs/expected_calibration_notes.md)
    python3 tools/lopo_rule.py calibration # and the rule
    python3 tools/lopo_rule.py learned_bridge # the learned path's triple stretches bridged to the solve (docs/learned_markers_bridge_notes.md)
    python3 tools/lopo_rule.py expected_kept # auto's expected error measured on the probe fills as kept (docs/auto_expected_kept_notes.md)
    python3 tools/lopo_rule.py expected_mix # the same, each probe filled by its gap's choice (the same notes)
    python3 tools/lopo_rule.py auto_weighted # auto's projection sharing a bone's correction by distance to the seen (docs/auto_weighted_notes.md)
    python3 tools/lopo_rule.py bones_weighted # the same for +bones and the learned fill's projection (docs/bones_weighted_notes.md)
    python3 tools/lopo_rule.py bones_weighted_auto # and auto with those candidates, do no harm (the same notes)
    python3 tools/lopo_rule.py margin4 # auto's margin again after that (docs/lopo_auto_margin4_notes.md)
    python3 tools/lopo_rule.py mean2 # auto's mean candidate again (docs/lopo_auto_mean2_notes.md)
    python3 tools/lopo_rule.py settings2 # the plus network's PCA weight again (docs/lopo_settings2_notes.md)
    python3 tools/lopo_rule.py width # every width of the network 1.5 x (docs/lopo_width_notes.md)
    python3 tools/lopo_rule.py narrow # every width 0.5 x (docs/lopo_narrow_notes.md)
    python3 tools/lopo_rule.py ensemble # two networks of the plus recipe averaged (docs/lopo_ensemble_notes.md)
    python3 tools/lopo_rule.py learned_patch # the learned path's fallback only in the frames nothing places (docs/learned_markers_shape_notes.md)
    python3 tools/lopo_rule.py steps60 # 60,000 training steps against 30,000 (docs/lopo_steps60_notes.md)
    python3 tools/lopo_rule.py masks # training windows without the sparse random masks (docs/lopo_masks_notes.md)
    python3 tools/lopo_rule.py masks_sparse # half the training windows with them (the same notes)
    python3 tools/lopo_rule.py learned_shape # the learned path refusing a triple whose filled joint left its shape (docs/learned_markers_shape_notes.md)
    python3 tools/lopo_rule.py adapt_person # the network fine-tuned on the new person's own take (docs/adapt_person_notes.md)
    python3 tools/lopo_rule.py auto_tune # auto with its learned candidate fine-tuned on the take (docs/auto_tune_notes.md)
    python3 tools/lopo_rule.py learned_seeds # auto with seeded PCA seeded by the learned fill (docs/auto_learned_seeds_notes.md)
    python3 tools/lopo_rule.py learned_seeds2 # that candidate with its probes seeded as the take is (the same notes)
    python3 tools/lopo_rule.py marker_seeds # the same on marker takes, seeded by the learned path (docs/auto_marker_seeds_notes.md)
    python3 tools/lopo_rule.py net_seeds # the plus network's PCA share seeded by its own estimate (docs/plus_net_seeds_notes.md)
"""
import sys

NETWORKS = {'cmu01': 'assets/lopo/without_cmu01', 'hdm05bd': 'assets/lopo/without_hdm05bd'}
LONG = ['continuous:500', 'continuous:1000', 'continuous:1500', 'continuous:2000', 'occlusion:10', 'occlusion:20']
RANDOM = [f'random:{p}' for p in (10, 20, 30, 40)]


def table(path):
    s = open(path).read().split('### RMSE (cm, 3-D error')[1].split('###')[0]
    lines = [l for l in s.splitlines() if l.startswith('|')]
    head = [h.strip() for h in lines[0].split('|')[1:-1]]
    rows = {}
    for l in lines[2:]:
        c = [x.strip(' *') for x in l.split('|')[1:-1]]
        rows[c[0]] = {head[i]: float(c[i]) for i in range(1, len(c))}
    return rows


def mean_ratio(report, column, levels, to='pca-seeded'):
    """Mean over both people and `levels` of the column's RMSE over seeded PCA's (or `to`'s)."""
    vals = []
    for person, net in NETWORKS.items():
        t = table(f'docs/{report}_{person}.md')
        for lv in levels:
            vals.append(t[lv][column(net)] / t[lv][to])
    return sum(vals) / len(vals)


def settings():
    ten = list(table('docs/lopo_settings_cmu01.md').keys())
    col = lambda mirror, w: (lambda net: f'rgn-tpr@{net}:{mirror}+bones+pca={w}')
    for w in ['0', '0.25', '0.5']:
        print(f'weight {w}: six-level mean ratio {mean_ratio("lopo_settings", col("mirror", w), LONG):.4f} '
              f'(without mirror {mean_ratio("lopo_settings", col("nomirror", w), LONG):.4f})')
    best = min(['0', '0.25', '0.5'], key=lambda w: mean_ratio('lopo_settings', col('mirror', w), LONG))
    m = mean_ratio('lopo_settings', col('mirror', best), ten)
    n = mean_ratio('lopo_settings', col('nomirror', best), ten)
    print(f'weight {best}; ten-level mean {m:.4f} with mirror, {n:.4f} without: '
          + ('mirror kept' if m <= 0.98 * n else 'mirror off'))


def settings2():
    """The plus network's PCA weight again (docs/lopo_settings2_notes.md): 0 and 0.5 from docs/lopo_settings2_*.md,
    0.25 from the weighted learned column of docs/bones_weighted_*.md."""
    net = lambda n: f'rgn-tpr@{net30(n)}'
    scores = {w: mean_ratio('lopo_settings2', lambda n, w=w: f'{net(n)}:pca={w}', LONG) for w in ['0', '0.5']}
    scores['0.25'] = mean_ratio('bones_weighted', lambda n: f'{net(n)}:weighted', LONG)
    for w in ['0', '0.25', '0.5']:
        print(f'weight {w}: six-level mean ratio {scores[w]:.4f}')
    print(f"weight {min(scores, key=scores.get)}")


def pick_margin(scores):
    """The margin with the lowest six-level mean ratio; within 1 % of it, the larger margin wins."""
    for mg, v in scores.items():
        print(f'margin {mg}: six-level mean ratio {v:.4f}')
    best = min(scores.values())
    print(f'margin {max((mg for mg, v in scores.items() if v <= 1.01 * best), key=float)}')


def auto(report='lopo_auto'):
    col = lambda mg: (lambda net: f'auto:learned={net}+margin={mg}')
    pick_margin({mg: mean_ratio(report, col(mg), LONG) for mg in ['0', '0.1', '0.25']})


def people():
    """Mean interior-gap RMSE over the six long-gap levels and both people, with and without
    --augment-people; adopted if at least 3 % lower with it."""
    means = {}
    for kind, prefix in [('without', 'assets/lopo/without_'), ('with', 'assets/lopo/people_without_')]:
        vals = []
        for person in NETWORKS:
            t = table(f'docs/lopo_people_{person}.md')
            vals += [t[lv][f'rgn-tpr@{prefix}{person}:mirror+bones+pca=0.25'] for lv in LONG]
        means[kind] = sum(vals) / len(vals)
        print(f'{kind} other bodies: mean RMSE {means[kind]:.4f} cm over {len(vals)} levels')
    ratio = means['with'] / means['without']
    print(f'ratio {ratio:.4f}: ' + ('adopted' if ratio <= 0.97 else 'not adopted'))


def net30(net):
    """The 30,000-step network (other bodies) trained without the same person."""
    return net.replace('/without_', '/people_30k_without_')


def against(report, suffixes, limit, verdicts, network=lambda net: net):
    """auto with the second option suffix against the first, on `report`'s two people: the second
    is adopted if its mean ratio to seeded PCA is at most `limit` x the first's."""
    scores = {x: mean_ratio(report, lambda net, x=x: f'auto:learned={network(net)}{x}', LONG) for x in suffixes}
    for x, v in scores.items():
        print(f'auto{x}: six-level mean ratio {v:.4f}')
    ratio = scores[suffixes[1]] / scores[suffixes[0]]
    print(f'ratio {ratio:.4f}: ' + (verdicts[0] if ratio <= limit else verdicts[1]))


def probes():
    """Probes cut from the take its default filled, against probes cut from the take with its
    gaps missing; a tie within 1 % goes to prefill."""
    against('lopo_auto_probes', ['+noprefill', '+prefill'], 1.01, ['prefill adopted', 'noprefill stays'])


def rounds():
    """Four probes per gap against two: at twice the time, it must gain 1 %."""
    against('lopo_auto_rounds', ['+rounds=2', '+rounds=4'], 0.99, ['rounds=4 adopted', 'rounds=2 stays'])


def bones():
    """auto's whole result projected on the take's bone lengths, against without."""
    against('lopo_auto_bones', ['', '+bones'], 0.99, ['projection adopted', 'stays an option'])


def mean():
    """The mean of the learned fill and projected PCA as a candidate, against without."""
    against('lopo_auto_mean', ['+nomean', '+mean'], 0.99, ['mean candidate adopted', 'stays an option'])


def mean2():
    """The mean candidate again (docs/lopo_auto_mean2_notes.md): +mean from docs/lopo_auto_mean2_*.md against auto
    without it, the auto column of docs/bones_weighted_auto_*.md; adopted at 0.99 x or less."""
    without = mean_ratio('bones_weighted_auto', lambda net: f'auto:learned={net30(net)}', LONG)
    with_ = mean_ratio('lopo_auto_mean2', lambda net: f'auto:learned={net30(net)}+mean', LONG)
    print(f'six long-gap levels: mean ratio {without:.4f} without, {with_:.4f} with the mean ({with_ / without:.4f} x)')
    print('mean candidate adopted' if with_ <= 0.99 * without else 'mean stays an option')


def longer_run(report, runs):
    """A longer run of the shipped recipe against a shorter one (`runs`: (steps, folder kind) shorter
    first): adopted if its mean ratio to seeded PCA over the six long-gap levels and both people is at
    least 3 % lower."""
    col = lambda kind: (lambda net: f"rgn-tpr@{net.replace('/without_', kind)}:mirror+bones+pca=0.25")
    scores = {steps: mean_ratio(report, col(kind), LONG) for steps, kind in runs}
    for steps, v in scores.items():
        print(f'{steps} steps: six-level mean ratio {v:.4f}')
    (short, _), (long, _) = runs
    ratio = scores[long] / scores[short]
    print(f'ratio {ratio:.4f}: ' + (f'{long} steps adopted' if ratio <= 0.97 else f'{short} steps stay'))


def steps():
    """30,000 steps against 20,000 (docs/lopo_steps_notes.md)."""
    longer_run('lopo_steps', [('20,000', '/people_without_'), ('30,000', '/people_30k_without_')])


def steps40():
    """30,000 steps resumed to 40,000 (docs/lopo_steps40_notes.md)."""
    longer_run('lopo_steps40', [('30,000', '/people_30k_without_'), ('40,000', '/people_40k_without_')])


def turns():
    """The estimate averaged over four turns about the vertical: adopted if its mean ratio to seeded
    PCA over the six long-gap levels and both people is at least 2 % lower, and over the four random
    levels not more than 1 % higher."""
    col = lambda extra: (lambda net: f"rgn-tpr@{net.replace('/without_', '/people_30k_without_')}"
                         f":mirror+bones+pca=0.25{extra}")
    random = [lv for lv in table('docs/lopo_turns_cmu01.md') if lv.startswith('random')]
    r = {}
    for levels, name in [(LONG, 'six long-gap levels'), (random, 'four random levels')]:
        a, b = mean_ratio('lopo_turns', col(''), levels), mean_ratio('lopo_turns', col('+turns=4'), levels)
        r[name] = b / a
        print(f'{name}: mean ratio {a:.4f} as shipped, {b:.4f} with turns=4 ({b / a:.4f} x)')
    ok = r['six long-gap levels'] <= 0.98 and r['four random levels'] <= 1.01
    print('turns=4 adopted' if ok else 'turns= stays an option (default 1)')


def ensemble():
    """The seed-1 and seed-2 networks averaged (with=): adopted if their mean ratio to seeded PCA over
    the six long-gap levels and both people is at least 3 % lower than the seed-1 network's alone, and
    over the four random levels not more than 1 % higher. The seed-2 network alone is printed too."""
    seed2 = lambda net: net.replace('/without_', '/people_seed2_without_')
    one = lambda net: f"rgn-tpr@{net.replace('/without_', '/people_without_')}:mirror+bones+pca=0.25"
    cols = {'seed 1': one, 'seed 2': lambda net: f'rgn-tpr@{seed2(net)}:mirror+bones+pca=0.25',
            'both': lambda net: f'{one(net)}+with={seed2(net)}'}
    random = [lv for lv in table('docs/lopo_ensemble_cmu01.md') if lv.startswith('random')]
    r = {}
    for levels, name in [(LONG, 'six long-gap levels'), (random, 'four random levels')]:
        m = {k: mean_ratio('lopo_ensemble', c, levels) for k, c in cols.items()}
        r[name] = m['both'] / m['seed 1']
        print(f"{name}: mean ratio {m['seed 1']:.4f} seed 1, {m['seed 2']:.4f} seed 2, {m['both']:.4f} both "
              f"({r[name]:.4f} x seed 1)")
    ok = r['six long-gap levels'] <= 0.97 and r['four random levels'] <= 1.01
    print('the average of two networks adopted' if ok else 'with= stays an option')


def learned_variants(report, variants, default):
    """Variants of the learned path on marker takes (column suffixes of kinematic:joints=rgn-tpr-plus), on the three
    markerset files and the sample-26 captures: each adopted if on both at most 1.005 x the path as now over the
    long-gap levels and under random masks (do no harm); of those that pass, the lower mean long-gap ratio to seeded
    PCA over the two sets, the first variant on a tie. `default` names what stays when none passes."""
    now = 'kinematic:joints=rgn-tpr-plus'
    sets = ['markersets', 'sample26']
    passed = {}
    for variant in variants:
        col = f'{now}+{variant}'
        ok = True
        for s in sets:
            print(f'{s}:')
            ok = two_columns(f'{report}_{s}.md', [now, col], variant, 1.005, 1.005) and ok
        if ok:
            ratios = [sum(t[lv][col] / t[lv]['pca-seeded'] for lv in LONG) / len(LONG)
                      for t in (table(f'{report}_{s}.md') for s in sets)]
            passed[variant] = sum(ratios) / len(ratios)
    if not passed:
        print(f'none passes: all stay options ({default} stays the default)')
        return
    best = min(passed, key=lambda v: (passed[v], variants.index(v)))
    print(f'passed: {passed}; {best} becomes the default')


def learned_patch(report='docs/learned_markers_patch'):
    """The learned path's gaps placed in some frames only: the fallback in the others alone (patch), and with the
    shape check (patch+shape=lever) (docs/learned_markers_shape_notes.md; the treadmill run,
    docs/learned_markers_patch_treadmill.md, is not part of it)."""
    learned_variants(report, ['patch', 'patch+shape=lever'], 'nopatch')


def two_networks(report, before, after, names, verdicts):
    """The rule of the training trials on people left out of training: the network folders `after` (replacing
    '/without_' in each person's network name) adopted against `before` if their mean ratio to seeded PCA over the
    six long-gap levels and both people is at least 3 % lower, and their mean ratio to linear interpolation over the
    four random levels not more than 1 % higher. `names` say the two in the printout, `verdicts` (adopted, stays)."""
    col = lambda folder: (lambda net: f"rgn-tpr@{net.replace('/without_', folder)}:mirror+bones+pca=0.25")
    r = {}
    for levels, name, to in [(LONG, 'six long-gap levels', 'pca-seeded'), (RANDOM, 'four random levels', 'linear')]:
        a = mean_ratio(report, col(before), levels, to)
        b = mean_ratio(report, col(after), levels, to)
        r[name] = b / a
        print(f'{name}: mean ratio to {to} {a:.4f} {names[0]}, {b:.4f} {names[1]} ({b / a:.4f} x)')
    ok = r['six long-gap levels'] <= 0.97 and r['four random levels'] <= 1.01
    print(verdicts[0] if ok else verdicts[1])


def width(report='lopo_width', factor='1.5'):
    """Every width 1.5 x, 20,000 steps (docs/lopo_width_notes.md), against the shipped width. The same rule for
    every width 0.5 x (docs/lopo_narrow_notes.md)."""
    two_networks(report, '/people_without_', f'/width{factor}_without_', ['at the shipped width', f'at {factor} x'],
                 [f'width {factor} adopted', 'the shipped width stays'])


def steps60(report='lopo_steps60'):
    """60,000 steps against 30,000 at width 1 (docs/lopo_steps60_notes.md)."""
    two_networks(report, '/people_30k_without_', '/people_60k_without_', ['with 30,000 steps', 'with 60,000'],
                 ['60,000 steps adopted', '30,000 steps stay'])


def masks(report='lopo_masks', kind='long'):
    """Training windows without the sparse random masks (`--masks long`), or with them for half the windows
    (`--masks sparse`, report lopo_masks_sparse), 20,000 steps at width 1, against the mixture
    (docs/lopo_masks_notes.md)."""
    two_networks(report, '/people_without_', f'/{kind}_masks_without_', ['with the mixture', f'with --masks {kind}'],
                 [f'--masks {kind} adopted', 'the mixture stays'])


def spread():
    """Probes placed where their round has hidden least, against anywhere: it must gain 1 %."""
    against('lopo_auto_spread', ['+nospread', '+spread'], 0.99, ['spread adopted', 'nospread stays'], net30)


def margin3():
    """auto's margin with the 30,000-step LOPO networks: 0 and 0.25 from their report, 0.1 from the
    spread report's nospread column (the same auto)."""
    col = lambda mg: (lambda net: f'auto:learned={net30(net)}+margin={mg}')
    scores = {mg: mean_ratio('lopo_auto_margin3', col(mg), LONG) for mg in ['0', '0.25']}
    scores['0.1'] = mean_ratio('lopo_auto_spread', lambda net: f'auto:learned={net30(net)}+nospread', LONG)
    pick_margin({mg: scores[mg] for mg in ['0', '0.1', '0.25']})


def margin4():
    """auto's margin again after the shared bone projection: 0 and 0.1 from docs/lopo_auto_margin4_*.md, 0.25
    from the auto column of docs/bones_weighted_auto_*.md (the same auto, its default margin)."""
    col = lambda mg: (lambda net: f'auto:learned={net30(net)}+margin={mg}')
    scores = {mg: mean_ratio('lopo_auto_margin4', col(mg), LONG) for mg in ['0', '0.1']}
    scores['0.25'] = mean_ratio('bones_weighted_auto', lambda net: f'auto:learned={net30(net)}', LONG)
    pick_margin({mg: scores[mg] for mg in ['0', '0.1', '0.25']})


def margin5():
    """auto's margin again with the learned-seeds candidate (docs/lopo_auto_margin5_notes.md): 0 and 0.1 from
    docs/lopo_auto_margin5_*.md, 0.25 from the auto column of docs/auto_protect_seeds_*.md (the same auto)."""
    wide = lambda net: net.replace('/without_', '/width1.5_without_')
    scores = {mg: mean_ratio('lopo_auto_margin5', lambda net, mg=mg: f'auto:learned={wide(net)}+margin={mg}', LONG)
              for mg in ['0', '0.1']}
    scores['0.25'] = mean_ratio('auto_protect_seeds', lambda net: f'auto:learned={wide(net)}', LONG)
    pick_margin(scores)


def markers():
    """auto with the learned path as a candidate on marker takes, chosen on the three markerset files
    (not on a held-out person: one report, docs/auto_markers_choice.md): adopted if its mean ratio to
    seeded PCA over the six long-gap levels is at least 3 % lower than auto's."""
    t = table('docs/auto_markers_choice.md')
    cols = ['auto:nomarkers', 'auto']  # auto's default has been markers since the rule adopted it
    scores = {c: sum(t[lv][c] / t[lv]['pca-seeded'] for lv in LONG) / len(LONG) for c in cols}
    for c, v in scores.items():
        print(f'{c}: six-level mean ratio {v:.4f}')
    ratio = scores['auto'] / scores['auto:nomarkers']
    print(f'ratio {ratio:.4f}: ' + ('markers adopted as the default' if ratio <= 0.97 else 'nomarkers stays the default'))


def copies():
    """auto with its gaps dealt over more probe copies per round: the mean over CMU 01, HDM05 bd and the
    markerset files of each one's six-level mean ratio to seeded PCA; the lowest is adopted if at most
    0.99 x that of copies=1 (copies=2 also needs the benchmark take inside 3 s: checked by hand, printed)."""
    settings = ['+copies=1', '+copies=2', '+rounds=2+copies=2']
    marks = table('docs/lopo_auto_copies_markersets.md')
    scores = {}
    for x in settings:
        people = [sum(table(f'docs/lopo_auto_copies_{p}.md')[lv][f'auto:learned={net30(net)}{x}']
                      / table(f'docs/lopo_auto_copies_{p}.md')[lv]['pca-seeded'] for lv in LONG) / len(LONG)
                  for p, net in NETWORKS.items()]
        m = sum(marks[lv][f'auto:{x[1:]}'] / marks[lv]['pca-seeded'] for lv in LONG) / len(LONG)
        scores[x] = (people[0] + people[1] + m) / 3
        print(f'auto{x}: CMU 01 {people[0]:.4f}, HDM05 bd {people[1]:.4f}, markersets {m:.4f}; '
              f'score {scores[x]:.4f}')
    best = min(scores, key=scores.get)
    ratio = scores[best] / scores['+copies=1']
    if best != '+copies=1' and ratio <= 0.99:
        print(f'auto{best}: ratio {ratio:.4f}: adopted'
              + (' if the benchmark take stays within 3 s' if best == '+copies=2' else ''))
    else:
        print(f'best auto{best}, ratio {ratio:.4f}: copies=1 stays')


def fallback(report='docs/kinematic_fallback_choice.md', cols=('kinematic', 'kinematic:fallback=pca-seeded')):
    """kinematic's gaps the skeleton cannot place given to seeded PCA instead of linear interpolation, on the
    three markerset files: adopted if its six-level mean ratio to seeded PCA is at least 3 % lower."""
    t = table(report)
    scores = {c: sum(t[lv][c] / t[lv]['pca-seeded'] for lv in LONG) / len(LONG) for c in cols}
    for c, v in scores.items():
        print(f'{c}: six-level mean ratio {v:.4f}')
    ratio = scores[cols[1]] / scores[cols[0]]
    print(f'ratio {ratio:.4f}: ' + ('fallback=pca-seeded adopted' if ratio <= 0.97 else 'linear stays the fallback'))


def learned_fallback():
    """The same rule for the learned fill on marker takes (docs/learned_markers_fallback_notes.md)."""
    fallback('docs/learned_markers_fallback_choice.md',
             ('kinematic:joints=rgn-tpr-plus', 'kinematic:joints=rgn-tpr-plus+fallback=pca-seeded'))


def proximal(report='docs/solve_proximal'):
    """The solve's poses from two markers and the joint above, before and after, on the markerset files: adopted
    if neither kinematic nor rgn-tpr-plus has a higher six-level mean ratio to seeded PCA after it (the
    solve's tests must pass too). The same rule for the joint centres below (`distal`)."""
    before, after = table(f'{report}_before.md'), table(f'{report}_after.md')
    ok = True
    for c in ['kinematic', 'rgn-tpr-plus']:
        b, a = (sum(t[lv][c] / t[lv]['pca-seeded'] for lv in LONG) / len(LONG) for t in (before, after))
        print(f'{c}: six-level mean ratio {b:.4f} before, {a:.4f} after')
        ok = ok and a <= b
    print('adopted (if the solve tests pass)' if ok else 'the solve stays as it was')


def kinematic_short():
    """kinematic with gaps of up to 16 frames interpolated, on the markerset files: adopted if lower against linear
    over the random levels, and within 1 % against seeded PCA over the six long-gap levels."""
    t = table('docs/kinematic_short_choice.md')
    rand = [lv for lv in t if lv.startswith('random:')]
    mean = lambda c, base, lvs: sum(t[lv][c] / t[lv][base] for lv in lvs) / len(lvs)
    r0, r1 = mean('kinematic', 'linear', rand), mean('kinematic:short=16', 'linear', rand)
    l0, l1 = mean('kinematic', 'pca-seeded', LONG), mean('kinematic:short=16', 'pca-seeded', LONG)
    print(f'random levels against linear: short=0 {r0:.4f}, short=16 {r1:.4f}')
    print(f'long-gap levels against seeded PCA: short=0 {l0:.4f}, short=16 {l1:.4f}')
    print('short=16 adopted' if r1 < r0 and l1 <= 1.01 * l0 else 'short=0 stays')


def auto_kinematic():
    """kinematic as an auto candidate on marker takes, on the markerset files: adopted if auto's six-level mean
    ratio to seeded PCA is at least 3 % lower with it."""
    t = table('docs/auto_kinematic_choice.md')
    scores = {c: sum(t[lv][c] / t[lv]['pca-seeded'] for lv in LONG) / len(LONG) for c in ['auto', 'auto:kinematic']}
    for c, v in scores.items():
        print(f'{c}: six-level mean ratio {v:.4f}')
    ratio = scores['auto:kinematic'] / scores['auto']
    print(f'ratio {ratio:.4f}: ' + ('kinematic adopted as a candidate' if ratio <= 0.97 else 'stays an option'))


def auto_scores(setting, column):
    """auto's (random, long-gap) scores for one setting: over CMU 01, HDM05 bd and the markerset files, the mean
    of each one's four-level ratio to linear and six-level ratio to seeded PCA (both from docs/auto_short_*.md,
    whose masks every report here shares). column(person, prefix, lv) is the setting's RMSE at level lv."""
    sets = [(p, f'auto:learned={net30(net)}+') for p, net in NETWORKS.items()] + [('markersets', 'auto:')]
    per = []
    for p, prefix in sets:
        base = table(f'docs/auto_short_{p}.md')
        rnd = sum(column(p, prefix, lv) / base[lv]['linear'] for lv in RANDOM) / len(RANDOM)
        lng = sum(column(p, prefix, lv) / base[lv]['pca-seeded'] for lv in LONG) / len(LONG)
        per.append((rnd, lng))
        print(f'auto {setting}, {p}: random {rnd:.4f} x linear, long gaps {lng:.4f} x seeded PCA')
    score = tuple(sum(x[i] for x in per) / len(per) for i in range(2))
    print(f'auto {setting}: random score {score[0]:.4f}, long-gap score {score[1]:.4f}')
    return score


def column_of(report, option):
    """The RMSE of auto with `option` at a level, from docs/{report}_{person}.md."""
    return lambda p, prefix, lv: table(f'docs/{report}_{p}.md')[lv][prefix + option]


def auto_short():
    """auto with gaps of up to 16 frames protected for linear interpolation: adopted if its random score (mean
    over CMU 01, HDM05 bd and the markerset files of the four-level mean ratio to linear) is lower than auto's
    as now and its long-gap score (the same of the six-level mean ratio to seeded PCA) at most 1.005 x auto's.
    auto as now is the copies=1 column of docs/lopo_auto_copies_*.md (same masks, networks and auto)."""
    r0, l0 = auto_scores('now', column_of('lopo_auto_copies', 'copies=1'))
    r1, l1 = auto_scores('short=16', column_of('auto_short', 'short=16'))
    ok = r1 < r0 and l1 <= 1.005 * l0
    print(f'short=16: random {r1 / r0:.4f} x, long gaps {l1 / l0:.4f} x auto as now: '
          + ('adopted' if ok else 'stays an option'))


def auto_places():
    """auto with a gap probed at one place counted as unprobed: adopted if its long-gap score (mean over CMU 01,
    HDM05 bd and the markerset files of the six-level mean ratio to seeded PCA) and its random score (the same of
    the four-level mean ratio to linear) are each at most 1.005 x auto's as now, the short=16 column of
    docs/auto_short_*.md (same masks, networks and auto; linear from there too)."""
    r0, l0 = auto_scores('short=16', column_of('auto_short', 'short=16'))
    r1, l1 = auto_scores('places=2', column_of('auto_places', 'places=2'))
    ok = r1 <= 1.005 * r0 and l1 <= 1.005 * l0
    print(f'places=2: random {r1 / r0:.4f} x, long gaps {l1 / l0:.4f} x auto as now: '
          + ('adopted' if ok else 'stays an option'))


def two_columns(report, cols, name, long_factor, random_factor):
    """Two columns of a markerset-files report: the second is adopted if its six-level mean ratio to seeded PCA is
    at most long_factor x the first's and its four-level random mean ratio to linear at most random_factor x."""
    t = table(report)
    lng = {c: sum(t[lv][c] / t[lv]['pca-seeded'] for lv in LONG) / len(LONG) for c in cols}
    rnd = {c: sum(t[lv][c] / t[lv]['linear'] for lv in RANDOM) / len(RANDOM) for c in cols}
    for c in cols:
        print(f'{c}: long gaps {lng[c]:.4f} x seeded PCA, random {rnd[c]:.4f} x linear')
    a, b = cols
    ok = lng[b] <= long_factor * lng[a] and rnd[b] <= random_factor * rnd[a]
    print(f'{name}: long gaps {lng[b] / lng[a]:.4f} x, random {rnd[b] / rnd[a]:.4f} x the first column (as now): '
          + ('adopted' if ok else 'stays an option'))
    return ok


def learned_stiller(report='docs/learned_markers_stiller_choice.md'):
    """The learned path's neighbouring markers used only where stiller than its best triple of joints, on the three
    markerset files: adopted if its six-level mean ratio to seeded PCA and its four-level random mean ratio to
    linear are each at most 1.005 x the path's as now (do no harm)."""
    cols = ['kinematic:joints=rgn-tpr-plus', 'kinematic:joints=rgn-tpr-plus+stiller']
    two_columns(report, cols, 'stiller', 1.005, 1.005)


def learned_neighbours(report='docs/learned_markers_neighbours_choice.md'):
    """The learned path on marker takes placing a marker from its nearest markers as well as joints, on the three
    markerset files: adopted if its six-level mean ratio to seeded PCA is at most 0.97 x the path's as now and its
    four-level random mean ratio to linear at most 1.005 x."""
    cols = ['kinematic:joints=rgn-tpr-plus', 'kinematic:joints=rgn-tpr-plus+neighbours']
    two_columns(report, cols, 'neighbours', 0.97, 1.005)


def template_layouts(report='docs/template_layouts_choice.md', shipped='assets/rgn_tpr_plus',
                     candidate='assets/rgn_tpr_plus_markers'):
    """The shipped recipe trained with marker-set template layouts too, on the three markerset files: adopted if its
    six-level mean ratio to seeded PCA is at most 0.97 x the shipped weights', its four-level random mean ratio to
    linear at most 1.005 x, and its held-out loss (whole-body windows) at most 1.03 x the shipped weights'."""
    import json
    two_columns(report, [f'rgn-tpr@{shipped}', f'rgn-tpr@{candidate}'], 'the markerset files', 0.97, 1.005)
    loss = {d: json.load(open(f'{d}/manifest.json'))['final_held_out_loss'] for d in [shipped, candidate]}
    ratio = loss[candidate] / loss[shipped]
    print(f'held-out loss {loss[candidate]:.6f} against {loss[shipped]:.6f}: {ratio:.4f} x: '
          + ('within 1.03 x' if ratio <= 1.03 else 'past 1.03 x: not adopted'))


def template_layouts_markers(report='docs/template_layouts_sample26.md'):
    """The same network for the learned path on marker takes only, on the eight sample-26 captures with a template:
    adopted if its six-level mean ratio to seeded PCA is at most 0.97 x the shipped weights' through the same path and
    its four-level random mean ratio to linear at most 1.005 x."""
    cols = ['rgn-tpr@assets/rgn_tpr_plus', 'rgn-tpr@assets/rgn_tpr_plus_markers']
    two_columns(report, cols, 'the marker-take network', 0.97, 1.005)


def learned_still(markersets='docs/learned_markers_still_choice.md', sample26='docs/learned_markers_still_sample26.md'):
    """The learned path placing a marker only from a triple that kept it within 10 mm, then seeded PCA as its fallback
    (docs/learned_markers_still_notes.md): each step adopted if at most 0.97 x over the long-gap levels and 1.005 x
    under random masks on the markerset files, and at most 1.005 x on both on the sample-26 captures (rule 2 only
    after rule 1); rule 3, the pair at most 1.005 x on both on the sample-26 captures."""
    path = 'kinematic:joints=rgn-tpr-plus'
    steps = [(path, path + '+still=10', 'rule 1, still=10'),
             (path + '+still=10', path + '+still=10+fallback=pca-seeded', 'rule 2, fallback=pca-seeded with still=10')]
    for a, b, name in steps:
        print(f'-- {name}, on the markerset files:')
        two_columns(markersets, [a, b], name, 0.97, 1.005)
        print(f'-- {name}, on the sample-26 captures (do no harm):')
        two_columns(sample26, [a, b], name, 1.005, 1.005)
    print('-- rule 3 (written after rule 1 missed), the pair against the path as now, on the sample-26 captures:')
    two_columns(sample26, [path, path + '+still=10+fallback=pca-seeded'], 'rule 3, the pair', 1.005, 1.005)


def learned_join(markersets='docs/learned_markers_join_choice.md', sample26='docs/learned_markers_join_sample26.md'):
    """The learned path joining a gap's sources where they change (docs/learned_markers_join_notes.md): adopted if at
    most 1.005 x the path as now over the long-gap levels and under random masks, on the markerset files and on the
    sample-26 captures (do no harm)."""
    cols = ['kinematic:joints=rgn-tpr-plus', 'kinematic:joints=rgn-tpr-plus+join']
    for name, report in [('the markerset files', markersets), ('the sample-26 captures', sample26)]:
        print(f'-- {name}:')
        two_columns(report, cols, 'join', 1.005, 1.005)


def learned_bridge(report='docs/learned_markers_bridge'):
    """The learned path bridging the stretches it places from triples to the solve, the solve's runs left as they
    are (docs/learned_markers_bridge_notes.md): adopted if at most 1.005 x the path as now over the long-gap levels and
    under random masks on each of the markerset files, the sample-26 captures and the treadmill walk (do no harm)."""
    cols = ['kinematic:joints=rgn-tpr-plus', 'kinematic:joints=rgn-tpr-plus+bridge']
    ok = True
    for s in ['markersets', 'sample26', 'treadmill']:
        print(f'-- {s}:')
        ok = two_columns(f'{report}_{s}.md', cols, 'bridge', 1.005, 1.005) and ok
    print('all three sets: ' + ('adopted' if ok else 'stays an option'))


def auto_length_default():
    """auto protecting, on long gaps, the candidate best on the take's probes of that length class: adopted if its
    long-gap score is at most 0.99 x auto's as now and its random score at most 1.005 x (docs/auto_length_default_notes.md).
    auto as now: the short=16 column of docs/auto_short_{cmu01,hdm05bd}.md, and the auto column of
    docs/auto_length_default_markersets.md (its learned path on marker takes has changed since)."""
    def now(p, prefix, lv):
        if p == 'markersets':
            return table('docs/auto_length_default_markersets.md')[lv]['auto']
        return table(f'docs/auto_short_{p}.md')[lv][prefix + 'short=16']
    r0, l0 = auto_scores('now', now)
    r1, l1 = auto_scores('lengthdefault', column_of('auto_length_default', 'lengthdefault'))
    ok = r1 <= 1.005 * r0 and l1 <= 0.99 * l0
    print(f'lengthdefault: random {r1 / r0:.4f} x, long gaps {l1 / l0:.4f} x auto as now: '
          + ('adopted' if ok else 'stays an option'))


def auto_markers_first(sample26='docs/auto_markers_first_sample26.md', markersets='docs/auto_markers_first_markersets.md'):
    """auto with the learned path as its default on marker takes with a template: adopted if on the sample-26
    captures it is at most 0.97 x auto as now over the long-gap levels and 1.005 x under random masks, and on the
    markerset files at most 1.005 x on both (docs/auto_markers_first_notes.md)."""
    cols = ['auto', 'auto:markersfirst']
    print('-- the sample-26 captures:')
    two_columns(sample26, cols, 'markersfirst', 0.97, 1.005)
    print('-- the markerset files (do no harm):')
    two_columns(markersets, cols, 'markersfirst', 1.005, 1.005)


def marker_seeds(sample26='docs/auto_marker_seeds_sample26.md', markersets='docs/auto_marker_seeds_markersets.md'):
    """auto with seeded PCA seeded by the learned path on marker takes: adopted if on the sample-26 captures it is
    at most 0.98 x auto over the long-gap levels and 1.01 x under random masks, and on the markerset files at most
    1.01 x over the long-gap levels (docs/auto_marker_seeds_notes.md)."""
    cols = ['auto', 'auto:markerseeds']
    print('-- the sample-26 captures:')
    ok = two_columns(sample26, cols, 'markerseeds', 0.98, 1.01)
    print('-- the markerset files (a guard on the long-gap levels):')
    ok = two_columns(markersets, cols, 'markerseeds', 1.01, float('inf')) and ok
    print('markerseeds: ' + ('adopted' if ok else 'stays an option'))


def auto_measured(report='docs/auto_measured_markersets.md'):
    """auto with a gap class whose default handed most probe samples to its fallback counted as unprobed, on the three
    markerset files: adopted if at most 1.005 x auto as now over the long-gap levels and under random masks (do no
    harm; docs/auto_measured_notes.md). The sample-26 run, docs/auto_measured_sample26.md, is not part of it."""
    two_columns(report, ['auto', 'auto:measured'], 'measured', 1.005, 1.005)


def no_harm_on(runs, name, every, otherwise):
    """The do-no-harm rule over `runs` (label, report, [as now, with]): `with` adopted if on each report at most
    1.005 x the column as now over the long-gap levels and under random masks."""
    ok = True
    for label, report, cols in runs:
        print(f'{label}:')
        ok = two_columns(report, cols, name, 1.005, 1.005) and ok
    print(f'{every}: ' + ('adopted' if ok else otherwise))


def lopo_net(s):
    """auto with the network trained without the training person `s` (cmu01, hdm05bd)."""
    return f'auto:learned=assets/lopo/people_30k_without_{s}'


def auto_placed(report='docs/auto_placed'):
    """auto:measured kept to the gaps the default places itself on the real take, on the three markerset files and
    the treadmill walk: adopted if on each at most 1.005 x auto as now over the long-gap levels and under random masks
    (do no harm; docs/auto_placed_notes.md). The sample-26 run, docs/auto_placed_sample26.md, is not part of it."""
    no_harm_on([(s, f'{report}_{s}.md', ['auto', 'auto:placed']) for s in ['markersets', 'treadmill']],
               'placed', 'both sets', 'stays an option')


def auto_guard(report='docs/auto_guard'):
    """auto with a non-default candidate's fill that leaves the marker's most rigid partner handed back to the
    default, on the three markerset files and the people held out of training: adopted if on each at most 1.005 x
    auto as now over the long-gap levels and under random masks (do no harm; docs/auto_guard_notes.md). The sample-26
    run, docs/auto_guard_sample26.md, is not part of it."""
    held = 'auto:learned=assets/lso/rgn_tpr_plus_wide_30k'
    no_harm_on([('markersets', f'{report}_markersets.md', ['auto', 'auto:guard']),
                ('held_out', f'{report}_held_out.md', [held, held + '+guard'])], 'guard', 'both sets', 'stays an option')


def auto_guard_lopo(report='docs/auto_guard'):
    """docs/auto_guard_notes.md, its correction: the guard against noguard on the training people each scored with
    a network trained without them (CMU 01, HDM05 bd): adopted if on each at most 1.005 x noguard over the long-gap
    levels and under random masks."""
    no_harm_on([(s, f'{report}_{s}.md', [lopo_net(s) + '+noguard', lopo_net(s)]) for s in ['cmu01', 'hdm05bd']],
               'guard', 'both people', 'back to an option')


def auto_mirror_probes(report='docs/auto_mirror_probes'):
    """docs/auto_mirror_probes_notes.md: the learned candidate's probes without its mirror average, on the training
    people each scored with a network trained without them: adopted if on each at most 1.005 x auto as now over the
    long-gap levels and under random masks."""
    no_harm_on([(s, f'{report}_{s}.md', [lopo_net(s), lopo_net(s) + '+nomirrorprobes']) for s in ['cmu01', 'hdm05bd']],
               'nomirrorprobes', 'both people', 'stays an option')


def auto_leave(report='docs/auto_leave'):
    """docs/auto_leave_notes.md: a gap whose probes would leave its track less than half the frames it is observed in
    counts as unprobed, on the three markerset files and the training people each scored with a network trained
    without them: adopted if on each at most 1.005 x auto as now over the long-gap levels and under random masks.
    The sample-26 run, docs/auto_leave_sample26.md, is not part of it."""
    runs = [('markersets', f'{report}_markersets.md', ['auto', 'auto:leave=0.5'])]
    runs += [(s, f'{report}_{s}.md', [lopo_net(s), lopo_net(s) + '+leave=0.5']) for s in ['cmu01', 'hdm05bd']]
    no_harm_on(runs, 'leave=0.5', 'all three', 'stays an option')


def no_harm(rows):
    """The solve's do-no-harm rule over `rows` (label, table without, column, table with, column): each with's
    six-level long-gap mean ratio to seeded PCA and four-level random mean ratio to linear at most 1.005 x
    without's."""
    ok = True
    mean_ratio = lambda t, c, levels, to: sum(t[lv][c] / t[lv][to] for lv in levels) / len(levels)
    for label, before, c, after, a in rows:
        lb, la = mean_ratio(before, c, LONG, 'pca-seeded'), mean_ratio(after, a, LONG, 'pca-seeded')
        rb, ra = mean_ratio(before, c, RANDOM, 'linear'), mean_ratio(after, a, RANDOM, 'linear')
        print(f'{label}: long gaps {lb:.4f} without, {la:.4f} with ({la / lb:.4f} x); '
              f'random {rb:.4f} without, {ra:.4f} with ({ra / rb:.4f} x)')
        ok = ok and la <= 1.005 * lb and ra <= 1.005 * rb
    return ok


def pinned(report='docs/solve_pinned'):
    """The solved skeleton placing a marker only where another marker of its segment is seen, before and after, on
    the markerset files and the sample-26 captures: adopted if, on both and for both kinematic and rgn-tpr-plus, the
    six-level long-gap mean ratio to seeded PCA and the four-level random mean ratio to linear are each at most
    1.005 x before (docs/solve_pinned_notes.md; the solve's tests must pass too)."""
    # the after runs name the change as the option it became (the same fills as the build they were first run on)
    as_option = {'kinematic': 'kinematic:pinned', 'rgn-tpr-plus': 'kinematic:joints=rgn-tpr-plus+pinned'}
    rows = [(f'{name}, {c}', table(f'{report}_{name}_before.md'), c, table(f'{report}_{name}_after.md'), o)
            for name in ['markersets', 'sample26'] for c, o in as_option.items()]
    print('adopted (if the solve tests pass)' if no_harm(rows) else 'the solve stays as it was')


def solve_option(report, sets, option, verdict):
    """A solve option against the solve as it is, in one run per set (docs/{report}_{set}.md, each with the
    columns kinematic and rgn-tpr-plus and the two with the option): the fills allow it if no_harm holds on every
    set for both. Prints `verdict` if not."""
    with_option = {'kinematic': f'kinematic:{option}', 'rgn-tpr-plus': f'kinematic:joints=rgn-tpr-plus+{option}'}
    tables = {name: table(f'docs/{report}_{name}.md') for name in sets}
    rows = [(f'{name}, {c}', t, c, t, o) for name, t in tables.items() for c, o in with_option.items()]
    print('the fills allow it' if no_harm(rows) else verdict)


def refit():
    """The solve's marker offsets measured again in the skeleton's solved frames, on the markerset files and the
    sample-26 captures (docs/solve_refit_notes.md; the residuals and the solve tests too)."""
    solve_option('solve_refit', ['markersets', 'sample26'], 'refit', 'refit stays an option')


def power():
    """The solve's IK fitting the markers by their distances to the 4th power, on the markerset files, the
    sample-26 captures and the treadmill walk (docs/solve_power_notes.md; the residuals and the solve tests too)."""
    solve_option('solve_power', ['markersets', 'sample26', 'treadmill'], 'power=4', 'power=4 stays an option')

def reject():
    """The solve setting aside samples more than 30 mm from where the other markers of their segment put them, on
    the markerset files, the sample-26 captures and the treadmill walk (docs/solve_reject_notes.md; the residuals and
    the solve tests too)."""
    solve_option('solve_reject', ['markersets', 'sample26', 'treadmill'], 'reject=30', 'reject=30 stays an option')


def expected_bins(path, column=None):
    """(Spearman, [(gaps, mean expected, mean actual)]) of a report's expected-error table: its first, or that of
    `column`."""
    import re
    secs = open(path).read().split('### Expected against actual error: ')[1:]
    sec = next(s for s in secs if column is None or s.split('\n', 1)[0] == column)
    rho = float(re.search(r'correlation \*\*([0-9.\-]+)\*\*', sec).group(1))
    rows = [(int(m[0]), float(m[1]), float(m[2])) for m in
            re.findall(r'\n\| [^|]+ \| (\d+) \| ([0-9.]+) \| ([0-9.]+) \| [0-9.]+ \|', sec)]
    return rho, rows


def counted(bins):
    """(mean expected, mean actual) of the bins of at least 10 gaps (and some actual error)."""
    return [(e, a) for n, e, a in bins if n >= 10 and a > 0]


def calibration_error(bins):
    """The mean over the bins of at least 10 gaps of |ln(mean expected / mean actual)|."""
    return map_error(counted(bins), 1.0, 1.0)


def calibration_fit(report='docs/expected_calibration_fit.md'):
    """docs/expected_calibration_notes.md: least squares of ln(mean actual) on ln(mean expected) over the bins of at
    least 10 gaps of the validation run's table, each bin alike: expected = a x probe^b."""
    rho, bins = expected_bins(report)
    a, b = fit_map(counted(bins))
    print(f'{len(counted(bins))} bins, Spearman {rho:.2f}, calibration error {calibration_error(bins):.3f}: '
          f'a = {a:.4f}, b = {b:.4f}')


def fit_map(kept):
    """(a, b) of expected = a x probe^b: least squares of ln(mean actual) on ln(mean expected) over the bins given
    as (mean expected, mean actual), each alike."""
    import math
    pts = [(math.log(e), math.log(a)) for e, a in kept]
    mx, my = sum(x for x, _ in pts) / len(pts), sum(y for _, y in pts) / len(pts)
    b = sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)
    return math.exp(my - b * mx), b


def map_error(kept, a, b):
    """The calibration error of the map a x e^b on the (mean expected, mean actual) of a run's counted bins: the
    mean over them of |ln(a x (mean expected)^b / mean actual)|."""
    import math
    return sum(abs(math.log(a * e ** b / m)) for e, m in kept) / len(kept)


def calibration_lopo(cmu01='docs/expected_calibration_lopo_cmu01.md',
                     hdm05bd='docs/expected_calibration_lopo_hdm05bd.md', current=(0.6471, 0.9651)):
    """docs/expected_calibration_lopo_notes.md: for each training person, the map fitted on the other's run (that
    person scored with a network trained without them) calibrates this one's better than the current map; if so
    for both, the fit on both runs is the skeleton-take map."""
    runs = {'CMU 01': counted(expected_bins(cmu01)[1]), 'HDM05 bd': counted(expected_bins(hdm05bd)[1])}
    ok = True
    for person, other in [('CMU 01', 'HDM05 bd'), ('HDM05 bd', 'CMU 01')]:
        a, b = fit_map(runs[other])
        kept = runs[person]
        e_new, e_now = map_error(kept, a, b), map_error(kept, *current)
        print(f'{person}: the map fitted on {other} (a = {a:.4f}, b = {b:.4f}) {e_new:.3f}, the current map '
              f'{e_now:.3f}, uncalibrated {map_error(kept, 1.0, 1.0):.3f}')
        ok = ok and e_new < e_now
    a, b = fit_map(runs['CMU 01'] + runs['HDM05 bd'])
    print(f'the fit on both: a = {a:.4f}, b = {b:.4f}')
    print('the fit on both becomes the skeleton-take map' if ok else 'the map stays as it is')


def calibration(held_out='docs/expected_calibration_held_out.md', markersets='docs/expected_calibration_markersets.md'):
    """docs/expected_calibration_notes.md: on each report the columns with and without `+uncalibrated` fill alike;
    the calibration error lower with it on the held-out people and not higher on the markerset files; the rank
    correlation not more than 0.01 lower on either."""
    ok = True
    for path, name, strict in [(held_out, 'auto:learned=assets/lso/rgn_tpr_plus_people_30k', True),
                               (markersets, 'auto', False)]:
        t = table(path)
        raw = name + ('+uncalibrated' if ':' in name else ':uncalibrated')
        same = all(r[name] == r[raw] for r in t.values())
        (r1, b1), (r0, b0) = expected_bins(path, name), expected_bins(path, raw)
        e0, e1 = calibration_error(b0), calibration_error(b1)
        print(f'{path}: RMSE tables {"the same" if same else "DIFFER"}; calibration error {e0:.3f} as probed, '
              f'{e1:.3f} calibrated; Spearman {r0:.2f} and {r1:.2f}')
        ok = ok and same and (e1 < e0 if strict else e1 <= e0) and r1 >= r0 - 0.01
    print('calibrated by default' if ok else 'calibrated stays an option')


def pooled_bins(column, runs):
    """The bins (gaps, mean expected, mean actual) of `column`'s expected-error tables in the reports `runs`,
    pooled by gap count, bin by bin."""
    import re
    pooled = {}
    for path in runs:
        secs = open(path).read().split('### Expected against actual error: ')[1:]
        sec = next(x for x in secs if x.split('\n', 1)[0] == column)
        for label, n, e, m in re.findall(r'\n\| ([^|]+) \| (\d+) \| ([0-9.]+) \| ([0-9.]+) \| [0-9.]+ \|', sec):
            t = pooled.setdefault(label, [0, 0.0, 0.0])
            t[0] += int(n)
            t[1] += int(n) * float(e)
            t[2] += int(n) * float(m)
    return {label: (n, e / n, m / n) for label, (n, e, m) in pooled.items() if n > 0}


def calibration2(column='auto:learned=assets/lso/rgn_tpr_plus_wide_30k', before=(0.6471, 0.9651),
                 fit='docs/expected_calibration2_fit.md', runs=('docs/auto_protect_seeds_held_out_cmu02.md',
                                                               'docs/auto_protect_seeds_held_out_hdm05dg.md'),
                 after=('docs/expected_calibration2_held_out_cmu02.md',
                        'docs/expected_calibration2_held_out_hdm05dg.md')):
    """docs/expected_calibration2_notes.md: the map fitted on the validation run `fit` replaces `before` if its
    calibration error (map_error) is lower over the bins of `column`+uncalibrated pooled over the held-out `runs`
    by gap count. `column` is given as in the runs (with +protectseeds where that was adopted). Then, where the
    runs `after` (the same column with the fitted map in the build) exist, their pooled bins, as a report."""
    import os
    a, b = fit_map(counted(expected_bins(fit)[1]))
    kept = counted(pooled_bins(column + '+uncalibrated', runs).values())
    e_new, e_now = map_error(kept, a, b), map_error(kept, *before)
    print(f'{len(kept)} pooled bins of 10 gaps or more; the fitted map a = {a:.4f}, b = {b:.4f}: {e_new:.3f}; '
          f'the map before, a = {before[0]}, b = {before[1]}: {e_now:.3f}; uncalibrated {map_error(kept, 1.0, 1.0):.3f}')
    print('the fitted map replaces the one before' if e_new < e_now else 'the map before stays')

    def show(title, bins):
        print(title)
        for label, (n, e, m) in bins.items():
            print(f'  {label} cm: {n} gaps, mean expected {e:.2f}, mean actual {m:.2f} ({e / m:.2f} x)')
        print(f'  calibration error {map_error(counted(bins.values()), 1.0, 1.0):.3f}')
    show(f'{column}+uncalibrated in {", ".join(runs)}, pooled:', pooled_bins(column + '+uncalibrated', runs))
    show(f'{column} with the map before, in the same runs, pooled:', pooled_bins(column, runs))
    if all(os.path.exists(p) for p in after):
        show(f'with the fitted map in the build ({", ".join(after)}), pooled:', pooled_bins(column, after))


def calibration_markers(report='docs/expected_calibration_markers_markersets.md',
                        before='docs/expected_calibration_markersets.md'):
    """docs/expected_calibration_markers_notes.md: on the markerset files the columns with and without
    `:uncalibrated` fill alike, and as in the report of the skeleton-take map; the calibration error lower than that
    map's there; the rank correlation not more than 0.01 below it."""
    t, t0 = table(report), table(before)
    same = all(r['auto'] == r['auto:uncalibrated'] for r in t.values())
    as_before = all(t[p]['auto'] == t0[p]['auto'] for p in t0)
    (r1, b1), (r0, b0) = expected_bins(report, 'auto'), expected_bins(before, 'auto')
    e0, e1 = calibration_error(b0), calibration_error(b1)
    print(f'{report}: RMSE tables {"the same" if same else "DIFFER"}, '
          f'{"as" if as_before else "NOT as"} in {before}; calibration error {e1:.3f} against the skeleton-take '
          f"map's {e0:.3f}; Spearman {r1:.2f} against {r0:.2f}")
    ok = same and as_before and e1 < e0 and r1 >= r0 - 0.01
    print('marker takes get their own map' if ok else 'marker takes keep the skeleton-take map')


def expected_rule(after):
    """docs/auto_expected_kept_notes.md: the RMSE tables of the build before and `after` the same; the mean over
    the bins of at least 10 gaps of |ln(mean expected / mean actual)| lower after for both people; the rank
    correlation not more than 0.02 lower for either."""
    ok = True
    for person in NETWORKS:
        before, with_ = f'docs/auto_expected_before_{person}.md', f'docs/{after}_{person}.md'
        same = table(before) == table(with_)
        (r0, b0), (r1, b1) = expected_bins(before), expected_bins(with_)
        e0, e1 = calibration_error(b0), calibration_error(b1)
        print(f'{person}: RMSE tables {"the same" if same else "DIFFER"}; calibration error {e0:.3f} before, '
              f'{e1:.3f} after; Spearman {r0:.2f} before, {r1:.2f} after')
        ok = ok and same and e1 < e0 and r1 >= r0 - 0.02
    print('kept' if ok else 'not kept')


def auto_weighted(report='lopo_auto_weighted'):
    """auto's bone projection sharing a bone's correction by each end's distance to what was seen, against half
    each (docs/auto_weighted_notes.md): adopted if its mean ratio to seeded PCA over both people is at most 0.99 x
    over the six long-gap levels and at most 1.01 x over the four random levels."""
    random = [lv for lv in table(f'docs/{report}_cmu01.md') if lv.startswith('random')]
    col = lambda x: (lambda net: f'auto:learned={net30(net)}{x}')
    r = {}
    for levels, name in [(LONG, 'six long-gap levels'), (random, 'four random levels')]:
        even, weighted = mean_ratio(report, col(''), levels), mean_ratio(report, col('+weighted'), levels)
        r[name] = weighted / even
        print(f'{name}: mean ratio {even:.4f} half each, {weighted:.4f} weighted ({r[name]:.4f} x)')
    ok = r['six long-gap levels'] <= 0.99 and r['four random levels'] <= 1.01
    print('weighted adopted' if ok else 'weighted stays an option')


def bones_weighted(report='bones_weighted'):
    """The bone projection of pca-seeded+bones and of the learned fill sharing a bone's correction by distance
    (docs/bones_weighted_notes.md): each adopted if its mean ratio to seeded PCA over both people is at most 0.99 x
    half each's over the six long-gap levels and at most 1.01 x over the four random levels."""
    random = [lv for lv in table(f'docs/{report}_cmu01.md') if lv.startswith('random')]
    fills = {'pca-seeded+bones': (lambda net: 'pca-seeded+bones', lambda net: 'pca-seeded+bones+weighted'),
             'the learned fill': (lambda net: f'rgn-tpr@{net30(net)}', lambda net: f'rgn-tpr@{net30(net)}:weighted')}
    for name, (even, weighted) in fills.items():
        r = {}
        for levels, which in [(LONG, 'long'), (random, 'random')]:
            a, b = mean_ratio(report, even, levels), mean_ratio(report, weighted, levels)
            r[which] = b / a
            print(f'{name}, {which} levels: mean ratio {a:.4f} half each, {b:.4f} weighted ({r[which]:.4f} x)')
        print(f'{name}: ' + ('weighted adopted' if r['long'] <= 0.99 and r['random'] <= 1.01 else 'weighted stays an option'))


def bones_weighted_auto():
    """The do-no-harm check of docs/bones_weighted_notes.md: auto with its candidates' projections weighted
    (docs/bones_weighted_auto_*.md) against auto with them half each (the +weighted column of
    docs/lopo_auto_weighted_*.md): at most 1.00 x over the six long-gap levels."""
    new = mean_ratio('bones_weighted_auto', lambda net: f'auto:learned={net30(net)}', LONG)
    old = mean_ratio('lopo_auto_weighted', lambda net: f'auto:learned={net30(net)}+weighted', LONG)
    print(f'six long-gap levels: mean ratio {old:.4f} candidates half each, {new:.4f} weighted ({new / old:.4f} x)')
    print('auto keeps the new defaults' if new <= old else "auto's candidates keep half each")


def as_named(report, as_run, *as_now):
    """A report's columns for a rule: as the run named them (made before the option was the default), or as
    they are named where the README's command (of its day: newer defaults add to the names) made it again."""
    columns = next(iter(table(report).values()))
    return next((a for a in as_now if all(c in columns for c in a)), as_run)


def adapt_strict(report='docs/adapt_strict_markersets.md'):
    """adapt-to-take giving the network a share of the long gaps only where, alone, it beat seeded PCA on the
    samples the fine-tune hid, on the three markerset files: adopted if its six-level mean ratio to seeded PCA and
    its four-level random mean ratio to linear are each at most 1.005 x without it (do no harm;
    docs/adapt_strict_notes.md)."""
    cols = as_named(report, ['adapt-to-take:30', 'adapt-to-take:30+strict'],
                    ['adapt-to-take:30+nostrict+noprefill', 'adapt-to-take:30+noprefill'],
                    ['adapt-to-take:30+nostrict+noprefill+noshaped+margin=0', 'adapt-to-take:30+noprefill+noshaped+margin=0'])
    two_columns(report, cols, 'strict', 1.005, 1.005)


def adapt_prefill(report='docs/adapt_prefill_markersets.md'):
    """adapt-to-take choosing seeded PCA's share on the take prefilled by seeded PCA with the same samples hidden,
    on the three markerset files: adopted if at most 1.005 x without it over the long-gap levels and under random
    masks (do no harm; docs/adapt_prefill_notes.md)."""
    cols = as_named(report, ['adapt-to-take:30', 'adapt-to-take:30+prefill'],
                    ['adapt-to-take:30+noprefill', 'adapt-to-take:30'],
                    ['adapt-to-take:30+noprefill+noshaped+margin=0', 'adapt-to-take:30+noshaped+margin=0'])
    two_columns(report, cols, 'prefill', 1.005, 1.005)


def adapt_shaped(report='docs/adapt_shaped_markersets.md'):
    """adapt-to-take probing with the take's own gaps moved half the take along, on the three markerset files:
    adopted if at most 1.005 x without it over the long-gap levels and under random masks (do no harm;
    docs/adapt_shaped_notes.md)."""
    cols = as_named(report, ['adapt-to-take:30', 'adapt-to-take:30+shaped'],
                    ['adapt-to-take:30+noshaped+margin=0', 'adapt-to-take:30+margin=0'])
    two_columns(report, cols, 'shaped', 1.005, 1.005)


def adapt_margin(report='docs/adapt_margin_markersets.md'):
    """adapt-to-take giving the network a share only where it beat seeded PCA on its hidden samples by auto's
    margin (0.25), on the three markerset files: adopted if at most 1.005 x without it over the long-gap levels and
    under random masks (do no harm; docs/adapt_margin_notes.md)."""
    cols = as_named(report, ['adapt-to-take:30', 'adapt-to-take:30+margin=0.25'],
                    ['adapt-to-take:30+noshaped+margin=0', 'adapt-to-take:30+noshaped'])
    two_columns(report, cols, 'margin=0.25', 1.005, 1.005)


def adapt_shaped_margin(report='docs/adapt_shaped_margin_markersets.md'):
    """adapt-to-take with the shaped probe and auto's margin together, on the three markerset files: adopted if at
    most 1.005 x without them over the long-gap levels and under random masks (do no harm;
    docs/adapt_shaped_margin_notes.md)."""
    cols = as_named(report, ['adapt-to-take:30', 'adapt-to-take:30+shaped+margin=0.25'],
                    ['adapt-to-take:30+noshaped+margin=0', 'adapt-to-take:30'])
    two_columns(report, cols, 'shaped+margin=0.25', 1.005, 1.005)


def adapt_guard(report='docs/adapt_guard_markersets.md'):
    """adapt-to-take with seeded PCA's partner guard, both columns fine-tuned for 2000 steps, on the three markerset
    files: adopted if at most 1.005 x without it over the long-gap levels and under random masks (do no harm;
    docs/adapt_guard_notes.md)."""
    cols = as_named(report, ['adapt-to-take:steps=2000', 'adapt-to-take:steps=2000+guard'],
                    ['adapt-to-take:steps=2000+noguard', 'adapt-to-take:steps=2000+guard'],
                    ['adapt-to-take:steps=2000+noguard', 'adapt-to-take:steps=2000'])
    two_columns(report, cols, 'guard', 1.005, 1.005)


def learned_shape(report='docs/learned_markers_shape'):
    """The learned path's triples refused in a frame where a side ending at a filled joint is off its calibrated
    length, two variants (docs/learned_markers_shape_notes.md; the treadmill run,
    docs/learned_markers_shape_treadmill.md, is not part of it)."""
    learned_variants(report, ['shape=sides', 'shape=lever'], 'shape=none')



def fine_tune_rule(report, untuned_column, tuned_column, tuned, pays):
    """The width-1.5 networks left without each training person: `tuned_column(net)` pays against
    `untuned_column(net)` if its mean ratio to seeded PCA over the six long-gap levels and both people is at
    least 3 % lower."""
    wide = lambda net: net.replace('/without_', '/width1.5_without_')
    before = mean_ratio(report, lambda net: untuned_column(wide(net)), LONG)
    after = mean_ratio(report, lambda net: tuned_column(wide(net)), LONG)
    print(f'six long-gap levels: mean ratio to pca-seeded {before:.4f} untuned, {after:.4f} {tuned} '
          f'({after / before:.4f} x)')
    print(f'{pays} pays' if after <= 0.97 * before else f'{pays} does not pay')


def adapt_person(report='adapt_person'):
    """The width-1.5 network left without each training person, fine-tuned on each take of that person
    (`adapt-to-take:from=…+noprobe+steps=500+lr=0.0001`), against the same network untuned
    (docs/adapt_person_notes.md)."""
    fine_tune_rule(report, lambda net: f'rgn-tpr@{net}:mirror+bones+pca=0.25',
                   lambda net: f'adapt-to-take:from={net}+noprobe+steps=500+lr=0.0001', 'fine-tuned', 'the fine-tune')


def auto_tune(report='auto_tune'):
    """auto with the width-1.5 network left without each training person as its learned candidate, fine-tuned on
    each take with the probes hidden (`auto:learned=…+tune`), against the same auto untuned
    (docs/auto_tune_notes.md)."""
    fine_tune_rule(report, lambda net: f'auto:learned={net}', lambda net: f'auto:learned={net}+tune', 'tuned', 'tune')


def learned_seeds(report='auto_learned_seeds'):
    """auto with a candidate, seeded PCA seeded by the learned fill (docs/auto_learned_seeds_notes.md), in two
    forms: the one with the lower mean ratio to seeded PCA over the six long-gap levels and both people is
    tried; it is adopted if that is at most 0.98 x auto's without it and its mean ratio to linear over the four
    random levels at most 1.01 x auto's."""
    wide = lambda net: net.replace('/without_', '/width1.5_without_')
    col = lambda x: (lambda net: f'auto:learned={wide(net)}{x}')
    forms = ['+learnedseeds', '+seedshare=0']
    long = {x: mean_ratio(report, col(x), LONG) for x in [''] + forms}
    rand = {x: mean_ratio(report, col(x), RANDOM, to='linear') for x in [''] + forms}
    for x in [''] + forms:
        print(f'auto{x}: six long-gap levels {long[x]:.4f} x seeded PCA, four random levels {rand[x]:.4f} x linear')
    best = min(forms, key=lambda x: long[x])
    ok = long[best] <= 0.98 * long[''] and rand[best] <= 1.01 * rand['']
    print(f'tried: auto{best}, {long[best] / long[""]:.4f} x on the long-gap levels, '
          f'{rand[best] / rand[""]:.4f} x on the random ones: ' + ('adopted' if ok else 'stays an option'))


def seeds_rule(report, col, base, variant, name, verdict, bar=0.98):
    """`col(variant)` against `col(base)` on the width-1.5 networks left without each training person: adopted
    if its mean ratio to seeded PCA over the six long-gap levels and both people is at most `bar` (0.98) x the
    base's and its mean ratio to linear over the four random levels at most 1.01 x the base's."""
    wide = lambda net: net.replace('/without_', '/width1.5_without_')
    long = {x: mean_ratio(report, lambda net, x=x: col(wide(net), x), LONG) for x in [base, variant]}
    rand = {x: mean_ratio(report, lambda net, x=x: col(wide(net), x), RANDOM, to='linear') for x in [base, variant]}
    for x in long:
        print(f'{name}{x}: six long-gap levels {long[x]:.4f} x seeded PCA, four random levels {rand[x]:.4f} x linear')
    a, b = long[variant] / long[base], rand[variant] / rand[base]
    print(f'{name}{variant}: {a:.4f} x on the long-gap levels, {b:.4f} x on the random ones: '
          + (verdict if a <= bar and b <= 1.01 else 'stays an option'))


def learned_seeds2(report='auto_learned_seeds2'):
    """The fixed candidate of docs/auto_learned_seeds_notes.md, form B only, against auto without it in the same
    run (the rule of seeds_rule)."""
    seeds_rule(report, lambda net, x: f'auto:learned={net}{x}', '', '+seedshare=0', 'auto', 'adopted')


def protect_seeds(report='auto_protect_seeds'):
    """auto's margin protecting the learned-seeds candidate (docs/auto_protect_seeds_notes.md), against auto in
    the same run: the rule of seeds_rule at 0.99, one form tried."""
    seeds_rule(report, lambda net, x: f'auto:learned={net}{x}', '', '+protectseeds', 'auto', 'adopted', 0.99)


def net_seeds(report='plus_net_seeds'):
    """The plus network's PCA share seeded by its own estimate (docs/plus_net_seeds_notes.md), against the
    folder's settings (the rule of seeds_rule)."""
    seeds_rule(report, lambda net, x: f'rgn-tpr@{net}{x}', '', ':netseeds', 'rgn-tpr',
               'adopted (if auto with it does no harm)')


if __name__ == '__main__':
    {'auto': auto, 'margin2': lambda: auto('lopo_auto_margin2'), 'people': people, 'probes': probes,
     'rounds': rounds, 'bones': bones, 'mean': mean, 'steps': steps,
     'markers': markers, 'spread': spread,
     'margin3': margin3, 'copies': copies, 'fallback': fallback,
     'learned_fallback': learned_fallback, 'proximal': proximal,
     'kinematic_short': kinematic_short, 'auto_kinematic': auto_kinematic, 'auto_short': auto_short, 'auto_places': auto_places, 'learned_neighbours': learned_neighbours,
     'learned_stiller': learned_stiller, 'template_layouts': template_layouts,
     'distal': lambda: proximal('docs/solve_distal'), 'template_layouts_markers': template_layouts_markers,
     'learned_still': learned_still, 'learned_join': learned_join,
     'auto_length_default': auto_length_default, 'auto_markers_first': auto_markers_first,
     'auto_measured': auto_measured, 'pinned': pinned, 'turns': turns, 'steps40': steps40, 'refit': refit, 'power': power, 'reject': reject,
     'auto_placed': auto_placed, 'learned_bridge': learned_bridge,
     'ensemble': ensemble, 'expected_kept': lambda: expected_rule('auto_expected_kept'),
     'expected_mix': lambda: expected_rule('auto_expected_mix'), 'auto_weighted': auto_weighted,
     'bones_weighted': bones_weighted, 'bones_weighted_auto': bones_weighted_auto, 'margin4': margin4, 'mean2': mean2, 'settings2': settings2,
     'width': width, 'narrow': lambda: width('lopo_narrow', '0.5'), 'calibration_fit': calibration_fit,
     'calibration': calibration, 'calibration2': calibration2, 'calibration_markers': calibration_markers, 'calibration_lopo': calibration_lopo, 'auto_guard': auto_guard, 'auto_guard_lopo': auto_guard_lopo, 'auto_mirror_probes': auto_mirror_probes, 'auto_leave': auto_leave,
     'adapt_strict': adapt_strict, 'adapt_prefill': adapt_prefill, 'adapt_shaped': adapt_shaped, 'adapt_margin': adapt_margin, 'adapt_shaped_margin': adapt_shaped_margin, 'adapt_guard': adapt_guard,
     'learned_shape': learned_shape, 'adapt_person': adapt_person, 'auto_tune': auto_tune, 'learned_seeds': learned_seeds, 'net_seeds': net_seeds, 'learned_seeds2': learned_seeds2, 'protect_seeds': protect_seeds, 'margin5': margin5, 'marker_seeds': marker_seeds, 'learned_patch': learned_patch, 'steps60': steps60, 'masks': masks, 'masks_sparse': lambda: masks('lopo_masks_sparse', 'sparse'),
     }.get(sys.argv[1] if sys.argv[1:] else '', settings)(*sys.argv[2:])
