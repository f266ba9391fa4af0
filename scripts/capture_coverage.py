#!/usr/bin/env python3
"""Uncertainty calibration of simulated captures over several seeds.

For each seed: runs `brdfkit capture --device sim` of an analytic paint on a plan, evaluates the
ground truth at the journaled geometries with `brdfkit eval`, and prints the median relative
error and the fractions of band values within 1u and 2u of the truth (68 % and 95 % expected).

    scripts/capture_coverage.py [--brdfkit build/cli/brdfkit] [--plan PLAN] [--material analytic:NAME] SEED...

Without --plan a default uniform plan is made with `brdfkit plan`.
"""
import argparse
import csv
import io
import subprocess
import sys
import tempfile
from pathlib import Path


def rows_of(text):
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].startswith('#')]
    return rows[0], rows[1:]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--brdfkit', default='build/cli/brdfkit')
    ap.add_argument('--plan')
    ap.add_argument('--material', default='analytic:metallic-blue')
    ap.add_argument('seeds', nargs='+')
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        plan = a.plan or str(tmp / 'plan.csv')
        if not a.plan:
            subprocess.run([a.brdfkit, 'plan', '--kind', 'uniform', '--out', plan], check=True, capture_output=True)
        print('seed  values  median|rel err|  within 1u  within 2u')
        for seed in a.seeds:
            session = tmp / f'session-{seed}'
            subprocess.run([a.brdfkit, 'capture', '--device', 'sim', '--seed', seed, '--sim-material', a.material,
                            '--plan', plan, '--out', str(session)], check=True, capture_output=True)
            header, rows = rows_of((session / 'capture.samples.csv').read_text())
            geometries = tmp / 'geometries.csv'
            geometries.write_text('theta_i,phi_i,theta_o,phi_o\n' + ''.join(','.join(r[1:5]) + '\n' for r in rows))
            eval_header, truth = rows_of(subprocess.run([a.brdfkit, 'eval', a.material, '--geometries', str(geometries)],
                                                        check=True, capture_output=True, text=True).stdout)
            n = within1 = within2 = 0
            errors = []
            for r, t in zip(rows, truth):
                if r[header.index('saturated')] == '1':
                    continue
                for band in 'rgb':
                    f, u = float(r[header.index('f_' + band)]), float(r[header.index('u_' + band)])
                    true = float(t[eval_header.index(band)])
                    n += 1
                    within1 += abs(f - true) <= u
                    within2 += abs(f - true) <= 2 * u
                    errors.append(abs(f - true) / true)
            errors.sort()
            print(f'{seed:>4}  {n:6d}  {100 * errors[len(errors) // 2]:13.4f} %  {100 * within1 / n:8.1f} %  '
                  f'{100 * within2 / n:8.1f} %')
    return 0


if __name__ == '__main__':
    sys.exit(main())
