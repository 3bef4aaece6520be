#!/usr/bin/env python3
"""Top-level module graph of a crate's src (a directory module counts as one module):
edges from `crate::<module>` references outside comments, cycles as strongly connected
components. Usage: launch_scripts/module_cycles.py crates/helicoid-node/src (exit 1 on a cycle)"""
import os, re, sys
src = sys.argv[1]
mods = {}
for root, _, files in os.walk(src):
    for f in files:
        if not f.endswith('.rs'):
            continue
        p = os.path.join(root, f)
        rel = os.path.relpath(p, src)
        top = rel.split(os.sep)[0]
        top = top[:-3] if top.endswith('.rs') else top
        if top in ('lib', 'main'):
            continue
        text = open(p).read()
        # drop tests modules and comments
        text = re.sub(r'#\[cfg\(test\)\]\s*mod tests\s*\{.*', '', text, flags=re.S)
        text = re.sub(r'//[^\n]*', '', text)
        deps = mods.setdefault(top, set())
        for m in re.findall(r'crate::([a-z_0-9]+)', text):
            if m != top:
                deps.add(m)
        for m in re.findall(r'use crate::\{([^}]*)\}', text):
            for part in m.split(','):
                part = part.strip().split('::')[0]
                if part and part != top:
                    deps.add(part)
# Tarjan
index, low, stack, on, sccs, n = {}, {}, [], set(), [], [0]
def strong(v):
    index[v] = low[v] = n[0]; n[0] += 1; stack.append(v); on.add(v)
    for w in mods.get(v, ()):
        if w not in mods: continue
        if w not in index:
            strong(w); low[v] = min(low[v], low[w])
        elif w in on:
            low[v] = min(low[v], index[w])
    if low[v] == index[v]:
        c = []
        while True:
            w = stack.pop(); on.discard(w); c.append(w)
            if w == v: break
        if len(c) > 1: sccs.append(sorted(c))
for v in sorted(mods):
    if v not in index: strong(v)
for c in sccs:
    print("cycle among:", ", ".join(c))
    for v in c:
        print("  ", v, "->", ", ".join(sorted(d for d in mods[v] if d in c)))
if not sccs:
    print("no import cycles among", len(mods), "modules")
sys.exit(1 if sccs else 0)
