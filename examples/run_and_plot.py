"""Run one short experiment from Python, read its bag back and draw one figure.

    python examples/run_and_plot.py --out runs/example

The whole graph (sim, reaching, walking, affect, decision, experimenter, recorder) runs in one
process (``compose``), in a ROS domain of its own; the run's folder gets its bag, params and
logs; the script then rebuilds the trials from the bag and plots the share of each choice per
epoch (``OUT/choices.png``).
"""

import argparse
from pathlib import Path

from neony_ros.analysis.plots import COLOURS, pyplot
from neony_ros.analysis.runs import read_run
from neony_ros.launch import pick_domains, run_one, RunSpec
from neony_ros.names import OPTIONS
from neony_ros.paths import default_params_file


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('runs/example'))
    parser.add_argument('--condition', default='elation')
    parser.add_argument('--epochs', type=int, default=4)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)

    # 1. One run: plain data in, a folder out (RunSpec and run_one: docs/launch.md).
    spec = RunSpec(protocol='robot', condition=args.condition, seed=args.seed,
                   epochs=args.epochs, out=str(args.out), params_file=str(default_params_file()),
                   domain_id=pick_domains(1, avoid=0)[0], force=True, compose=True,
                   experimenter={'trials_per_epoch': 5, 'onset_epoch': args.epochs // 2})
    folder = run_one(spec)
    print(f'run folder: {folder}')

    # 2. Its bag, read back: the trials, choices and affect of the run.
    run = read_run(folder)
    shares = run.data.choice_shares(run.epochs)  # [epochs, (reach, walk, none)]
    print(f'{run.data.n_trials} trials; choices per epoch (reach, walk, none):')
    for epoch, row in enumerate(shares, 1):
        print(f'  epoch {epoch}: ' + ', '.join(f'{share:.2f}' for share in row))

    # 3. One figure.
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 3))
    epochs = range(1, len(shares) + 1)
    for i, option in enumerate(OPTIONS):
        ax.plot(epochs, 100 * shares[:, i], marker='o', color=COLOURS[option], label=option)
    ax.axvline(run.onset_epoch + 0.5, color='grey', linestyle='--', label='walking onset')
    ax.set(xlabel='epoch', ylabel='% of trials', title=f'{args.condition}, seed {args.seed}')
    ax.legend(fontsize=8)
    fig.tight_layout()
    figure = Path(args.out) / 'choices.png'
    fig.savefig(figure, dpi=100)
    print(f'figure: {figure}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
