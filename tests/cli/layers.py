#!/usr/bin/env python3
"""The layers of src/ point one way (docs/architecture.md).

A layer is a folder of src/ (src/mesh/surfaces belongs to mesh); a private header under
include/ermorph/private/ belongs to the layer HEADERS names. A file of layer A depends on
layer B when it includes a private header of B (include/ermorph/private/... or a header in B's
folder) or uses a function or variable defined (not static) in a .c file of B. Fails, naming the
files, when a layer depends on a layer above it in LAYERS, or on a folder not listed there.
usage: layers.py [SOURCE_DIR]  (default: the checkout this script is in)"""
import os, re, sys

# bottom first; a layer may use only the layers before it
LAYERS = ["sys", "mesh", "energy", "gauge", "relax", "stability", "phase", "model", "scene", "physics", "app"]
# private headers under include/ermorph/private/ and the layer that owns them
HEADERS = {"kernels/": "sys", "sysimpl.h": "sys", "meshimpl.h": "mesh", "energyimpl.h": "energy", "energyterms.h": "energy",
           "selfavoidimpl.h": "energy", "hessasm.h": "energy", "modelimpl.h": "model", "sceneimpl.h": "scene"}

root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
src = os.path.join(root, "src")
CODE = re.compile(r'//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])\'', re.S)
DEF = re.compile(r'^(?!static\b)(?:const\s+)?[A-Za-z_][\w\s\*]*?\b(Erm\w+)\s*(?:\(|\[|=)', re.M)
GETTER = re.compile(r'^ERM_DEFINE_GETTER\((Erm\w+),', re.M)  # accessors defined by the sysimpl.h macro


private = os.path.join(root, "include", "ermorph", "private")


def layer_of(path):
    if os.path.commonpath([path, private]) == private:  # a private header belongs to its owner
        name = os.path.relpath(path, private).replace(os.sep, "/")
        return next((v for k, v in HEADERS.items() if name.startswith(k)), "unlisted header " + name)
    return os.path.relpath(path, src).split(os.sep)[0]


files = []
for top in (src, private):
    for d, _, names in os.walk(top):
        files += [os.path.join(d, n) for n in names if n.endswith((".c", ".h"))]
text = {f: open(f, encoding="utf-8", errors="replace").read() for f in files}
owner = {}  # symbol -> layer
for f in files:
    if f.endswith(".c"):
        code = CODE.sub(lambda m: "" if m.group(0)[0] == "/" else '""', text[f])
        for sym in GETTER.findall(code) + DEF.findall(code):
            owner.setdefault(sym, layer_of(f))

bad = []
edges = {}
for f in sorted(files):
    a = layer_of(f)
    t = text[f]
    deps = []
    for inc in re.findall(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', t, re.M):
        if inc.startswith("ermorph/private/"):
            name = inc[len("ermorph/private/"):]
            b = next((v for k, v in HEADERS.items() if name.startswith(k)), None)
            if b is None:
                bad.append(f"{os.path.relpath(f, root)}: includes {inc}, whose layer is not listed in {__file__}")
                continue
            deps.append((b, "includes " + inc))
        elif not inc.startswith(("ermorph.h", "petsc", "slepc")) and "/" in inc:
            deps.append((layer_of(os.path.normpath(os.path.join(os.path.dirname(f), inc))), "includes " + inc))
    body = CODE.sub(lambda m: "" if m.group(0)[0] == "/" else '""', t)
    for sym in sorted(set(re.findall(r'\b(Erm\w+)\b', body))):
        if sym in owner:
            deps.append((owner[sym], "uses " + sym))
    for b, why in deps:
        if b == a:
            continue
        edges.setdefault((a, b), []).append(f"{os.path.relpath(f, root)} {why}")
for (a, b), whys in sorted(edges.items()):
    if a not in LAYERS or b not in LAYERS:
        bad.append(f"layer '{a if a not in LAYERS else b}' is not in LAYERS ({whys[0]})")
    elif LAYERS.index(b) > LAYERS.index(a):
        bad += [f"{a} -> {b} points up: {w}" for w in whys]
if "-v" in sys.argv[2:]:
    for (a, b), whys in sorted(edges.items()):
        print(a, "->", b, len(whys), whys[0])
for line in bad:
    print("FAIL", line)
print(f"{'FAIL' if bad else 'ok  '} {len(files)} files, {len(edges)} dependencies between layers, {len(bad)} pointing up or unknown")
sys.exit(1 if bad else 0)
