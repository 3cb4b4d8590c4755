#!/usr/bin/env python3
"""Generates `median5_network` in measure/src/median/mod.rs: the median of a
5x5 window whose columns are already sorted, as a straight-line sequence
of lane-wise min/max steps.

How the network is found:
1. Each row of column ranks (rank r of the five columns) is sorted: the
   optimal 5-step network on four of them, then the fifth inserted.
   A matrix with sorted columns keeps them sorted when its rows are
   sorted, so element (i, j) then has at least (i+1)(j+1)-1 values below
   it and (5-i)(5-j)-1 above: only 13 can be the median (rank 12 of 25),
   and it is the 7th of those 13.
2. The 13 candidates form five sorted runs (2, 3, 3, 3 and 2 long), which
   are merged by odd-even merges in the tree given (`--tree`, nested
   pairs of rank-row numbers), giving the 7th value.
3. That network is correct but wasteful. It is pruned greedily: each step,
   from the last to the first, is replaced by one of its inputs wherever
   the output stays the median of every column-sorted 0-1 window (6^5 of
   them: each column a run of zeros then ones). By the 0-1 principle (min
   and max commute with monotone maps, and so does the median) the pruned
   network is the median of every column-sorted window. Steps whose
   results are not used are dropped.

The 0-1 windows are evaluated bit-parallel: each value of the network is
a Python integer with one bit per window.

usage: median5_network.py [--tree '(((0, (1, 3)), 2), 4)'] [--search]
  prints the Rust statements; --search tries every merge tree and prints
  each new smallest (the default tree gave the fewest, 90 steps; merging
  by insertion instead of odd-even merges gave 94 at best).
"""
import argparse
import ast
import itertools
import sys

COLUMNS = 5
# Every column-sorted 0-1 window: zeros[k] = number of 0s in column k.
WINDOWS = list(itertools.product(range(6), repeat=COLUMNS))


def bits(pred):
    """The integer whose bit i says whether `pred` holds for window i."""
    v = 0
    for i, zeros in enumerate(WINDOWS):
        if pred(zeros):
            v |= 1 << i
    return v


# The inputs: c[r][k] (rank r of column k) is 1 when r >= zeros[k].
INPUTS = {('c', r, k): bits(lambda z, r=r, k=k: r >= z[k])
          for r in range(5) for k in range(COLUMNS)}
# The median is 1 when at least 13 of the 25 values are.
TARGET = bits(lambda z: sum(5 - x for x in z) >= 13)
# Candidates of each sorted rank row: its positions (0 = smallest).
CANDIDATES = {0: [3, 4], 1: [2, 3, 4], 2: [1, 2, 3], 3: [0, 1, 2], 4: [0, 1]}


class Network:
    """Steps `[name, 'min' | 'max', a, b]` in order (SSA)."""

    def __init__(self):
        self.steps = []

    def step(self, op, a, b):
        name = ('w', len(self.steps))
        self.steps.append([name, op, a, b])
        return name

    def min(self, a, b):
        return self.step('min', a, b)

    def max(self, a, b):
        return self.step('max', a, b)

    def cx(self, a, b):
        return self.min(a, b), self.max(a, b)


def sort4(net, a, b, c, d):
    a, b = net.cx(a, b)
    c, d = net.cx(c, d)
    a, c = net.cx(a, c)
    b, d = net.cx(b, d)
    b, c = net.cx(b, c)
    return [a, b, c, d]


def insert_sorted(net, s, e):
    """`e` into the sorted `s`: all ranks of the result."""
    out = [net.min(s[0], e)]
    for lo, hi in zip(s, s[1:]):
        out.append(net.max(lo, net.min(hi, e)))
    out.append(net.max(s[-1], e))
    return out


def merge(net, xs, ys):
    """Batcher's odd-even merge of the sorted `xs` and `ys` (any lengths):
    the even- and the odd-indexed values merged recursively, then each odd
    one compare-exchanged with the even one after it."""
    if not xs or not ys:
        return list(xs or ys)
    if len(xs) == 1 and len(ys) == 1:
        return list(net.cx(xs[0], ys[0]))
    even = merge(net, xs[0::2], ys[0::2])
    odd = merge(net, xs[1::2], ys[1::2])
    out = [even[0]]
    for k in range(max(len(odd), len(even) - 1)):
        a = odd[k] if k < len(odd) else None
        b = even[k + 1] if k + 1 < len(even) else None
        if a is not None and b is not None:
            out.extend(net.cx(a, b))
        else:
            out.append(a if a is not None else b)
    return out


def build(tree):
    """The network: rows sorted, then the candidate runs merged as `tree`
    says (nested pairs of rank-row numbers), the 7th value out."""
    net = Network()
    rows = []
    for r in range(5):
        v = [('c', r, k) for k in range(COLUMNS)]
        rows.append(insert_sorted(net, sort4(net, *v[:4]), v[4]))
    runs = [[rows[r][j] for j in CANDIDATES[r]] for r in range(5)]

    def merged(t):
        return runs[t] if isinstance(t, int) else merge(net, merged(t[0]), merged(t[1]))

    return net.steps, merged(tree)[6]


def trees(items):
    """Every merge tree over `items` (as nested pairs)."""
    if len(items) == 1:
        yield items[0]
        return
    for i in range(1, len(items)):
        for left in itertools.combinations(items, i):
            if items[0] in left:
                right = [x for x in items if x not in left]
                for a in trees(list(left)):
                    for b in trees(right):
                        yield (a, b)


def live(steps, out):
    need, keep = {out}, []
    for s in reversed(steps):
        if s[0] in need:
            keep.append(s)
            need.update(s[2:])
    return keep[::-1]


def output(steps, out, replace=None):
    """The network's output over all windows, with step `replace[0]`
    replaced by the value `replace[1]`."""
    val = dict(INPUTS)
    for name, op, a, b in steps:
        if replace and name == replace[0]:
            val[name] = val[replace[1]]
        else:
            val[name] = val[a] & val[b] if op == 'min' else val[a] | val[b]
    return val[out]


def prune(steps, out):
    steps = live(steps, out)
    changed = True
    while changed:
        changed = False
        for i in reversed(range(len(steps))):
            name, _, a, b = steps[i]
            for keep in (a, b):
                if output(steps, out, (name, keep)) == TARGET:
                    sub = lambda x: keep if x == name else x
                    steps = [[n, op, sub(x), sub(y)] for n, op, x, y in steps if n != name]
                    out = sub(out)
                    steps = live(steps, out)
                    changed = True
                    break
            if changed:
                break
    return steps, out


def rust(steps, out):
    names = {}

    def name(x):
        return f'c{x[1]}{x[2]}' if x[0] == 'c' else names[x]

    lines = []
    for i, (n, op, a, b) in enumerate(steps):
        names[n] = f'w{i}'
        f = 'vmin' if op == 'min' else 'vmax'
        lines.append(f'    let w{i} = {f}({name(a)}, {name(b)});')
    # The last step is the block's value.
    assert steps[-1][0] == out
    lines[-1] = lines[-1].split(' = ', 1)[1].rstrip(';')
    lines[-1] = '    ' + lines[-1]
    return '\n'.join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--tree', default='(((0, (1, 3)), 2), 4)')
    ap.add_argument('--search', action='store_true')
    args = ap.parse_args()
    if args.search:
        best = None
        for tree in trees(list(range(5))):
            steps, out = prune(*build(tree))
            if best is None or len(steps) < best:
                best = len(steps)
                print(best, tree, flush=True)
        return
    tree = ast.literal_eval(args.tree)
    steps, out = build(tree)
    assert output(steps, out) == TARGET, 'the unpruned network is not the median'
    steps, out = prune(steps, out)
    assert output(steps, out) == TARGET
    print(f'// {len(steps)} steps, merge tree {tree}', file=sys.stderr)
    print(rust(steps, out))


if __name__ == '__main__':
    main()
