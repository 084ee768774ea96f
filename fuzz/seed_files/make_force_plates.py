"""Two small C3D files with one force plate of type 4 (a calibration matrix) and one of type 1
(force, centre of pressure, free moment as channels), 10 frames of random data: seeds for the
c3d fuzz target, whose real seeds have only type-2 plates. Run from this folder: python3
make_force_plates.py (needs ezc3d and numpy; `gapless convert fp4.c3d -o x.trc --forces x.mot`
reads them)."""
import ezc3d
import numpy as np


def make(kind, path):
    c = ezc3d.c3d()
    c['parameters']['POINT']['RATE']['value'] = [100]
    c['parameters']['POINT']['LABELS']['value'] = ['M1', 'M2']
    c['parameters']['ANALOG']['RATE']['value'] = [200]
    c['parameters']['ANALOG']['LABELS']['value'] = [f'A{i}' for i in range(6)]
    moment, length = ('Nmm', 'Nmm') if kind == 4 else ('mm', 'mm')
    c['parameters']['ANALOG']['UNITS']['value'] = ['N', 'N', 'N', moment, length, 'Nmm']
    n = 10
    pts = np.random.rand(4, 2, n) * 100
    pts[3] = 1
    c['data']['points'] = pts
    c['data']['analogs'] = np.random.rand(1, 6, 2 * n) * 50
    c.add_parameter('FORCE_PLATFORM', 'USED', [1])
    c.add_parameter('FORCE_PLATFORM', 'TYPE', [kind])
    c.add_parameter('FORCE_PLATFORM', 'ZERO', [1, 3])
    c.add_parameter('FORCE_PLATFORM', 'CHANNEL', np.arange(1, 7).reshape(6, 1).tolist())
    corners = np.array([[0, 0, 0], [500, 0, 0], [500, 400, 0], [0, 400, 0]], float).T.reshape(3, 4, 1)
    c.add_parameter('FORCE_PLATFORM', 'CORNERS', corners.tolist())
    c.add_parameter('FORCE_PLATFORM', 'ORIGIN', [[1.0], [2.0], [-40.0]])
    if kind == 4:
        m = np.eye(6) + 0.01 * np.arange(36).reshape(6, 6)
        c.add_parameter('FORCE_PLATFORM', 'CAL_MATRIX', m.reshape(6, 6, 1).tolist())
    c.write(path)


make(4, 'fp4.c3d')
make(1, 'fp1.c3d')
