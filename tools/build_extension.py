"""Build the Blender extension zips, one per Blender Python and platform, with the core's
wheels bundled.

For every Blender Python (3.11: Blender 4.5 LTS to 5.0; 3.13: Blender 5.1 and later),
stages ``manifest.toml`` (as ``blender_manifest.toml``, with that Python's wheels and
Blender versions added), ``directional_addon/`` and ``core/`` into one package whose
``__init__.py`` hands over to ``directional_addon``; downloads the scipy and xatlas
wheels for that Python and every platform; then builds with Blender's own extension
tool (``--split-platforms``), names each zip after its Python
(``directional_fields-<version>-py311-linux_x64.zip``) and validates every zip with it.

Usage: python tools/build_extension.py --blender-ext PATH/blender_ext.py --valid-tags PATH/tags.py
       [--output-dir dist] [--platforms linux-x64 windows-x64 ...]
"""

import argparse
import os
import re
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WHEEL_REQUIREMENTS = ["scipy==1.17.1", "xatlas==0.0.11"]
# Blender versions whose Python each set of wheels is for: [min, max) as the manifest says
PYTHONS = {"3.11": ("4.5.0", "5.1.0"), "3.13": ("5.1.0", None)}
PLATFORM_TAGS = {
    "linux-x64": ["manylinux_2_28_x86_64", "manylinux_2_17_x86_64", "manylinux2014_x86_64"],
    "windows-x64": ["win_amd64"],
    "macos-arm64": ["macosx_12_0_arm64", "macosx_11_0_arm64"],
    "macos-x64": ["macosx_11_0_x86_64", "macosx_10_14_x86_64"],
}
ENTRY = '''"""Directional Fields for Blender (extension entry point)."""

from .directional_addon import register, unregister  # noqa: F401
'''


def download_wheels(cache, platforms, python):
    """Fetch the wheels for one Python and every platform into ``cache``; returns their names."""
    names = []
    for platform in platforms:
        target = os.path.join(cache, f"{platform}-py{python}")
        os.makedirs(target, exist_ok=True)
        have = [f for f in os.listdir(target) if f.endswith(".whl")]
        if len(have) < len(WHEEL_REQUIREMENTS):
            cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
                   "--no-deps", "--only-binary=:all:", "--python-version", python, "-d", target]
            for tag in PLATFORM_TAGS[platform]:
                cmd += ["--platform", tag]
            subprocess.run(cmd + WHEEL_REQUIREMENTS, check=True)
            have = [f for f in os.listdir(target) if f.endswith(".whl")]
        names += [os.path.join(target, f) for f in sorted(have)]
    return names


def stage(stage_dir, wheels, platforms, versions):
    if os.path.exists(stage_dir):
        shutil.rmtree(stage_dir)
    os.makedirs(os.path.join(stage_dir, "wheels"))
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "README.md")
    shutil.copytree(os.path.join(ROOT, "directional_addon"), os.path.join(stage_dir, "directional_addon"), ignore=ignore)
    shutil.copytree(os.path.join(ROOT, "core"), os.path.join(stage_dir, "core"), ignore=ignore)
    with open(os.path.join(stage_dir, "__init__.py"), "w") as f:
        f.write(ENTRY)
    for w in wheels:
        shutil.copy2(w, os.path.join(stage_dir, "wheels"))
    manifest = open(os.path.join(ROOT, "manifest.toml"), encoding="utf-8").read()
    wheel_list = "wheels = [\n" + "".join(f'  "./wheels/{os.path.basename(w)}",\n' for w in wheels) + "]\n"
    platform_list = "platforms = [" + ", ".join(f'"{p}"' for p in platforms) + "]\n"
    manifest = re.sub(r"^platforms = .*$\n", "", manifest, flags=re.M)
    low, high = versions
    manifest = re.sub(r'^blender_version_min = .*$', f'blender_version_min = "{low}"'
                      + (f'\nblender_version_max = "{high}"' if high else ""), manifest, flags=re.M)
    # top-level keys must precede the first [table]
    first_table = re.search(r"^\[", manifest, flags=re.M)
    at = first_table.start() if first_table else len(manifest)
    manifest = manifest[:at] + platform_list + wheel_list + "\n" + manifest[at:]
    with open(os.path.join(stage_dir, "blender_manifest.toml"), "w", encoding="utf-8") as f:
        f.write(manifest)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blender-ext", required=True, help="path to bl_pkg/cli/blender_ext.py")
    parser.add_argument("--valid-tags", required=True, help="path to _bpy_internal/extensions/tags.py")
    parser.add_argument("--output-dir", default=os.path.join(ROOT, "dist"))
    parser.add_argument("--cache-dir", default=os.path.join(ROOT, ".venv", "wheels"))
    parser.add_argument("--platforms", nargs="+", default=list(PLATFORM_TAGS), choices=list(PLATFORM_TAGS))
    args = parser.parse_args()

    os.makedirs(args.output_dir, exist_ok=True)
    for old in os.listdir(args.output_dir):
        if old.endswith(".zip"):
            os.remove(os.path.join(args.output_dir, old))
    tool = [sys.executable, args.blender_ext]
    built = []
    for python, versions in PYTHONS.items():
        wheels = download_wheels(args.cache_dir, args.platforms, python)
        stage_dir = os.path.join(ROOT, "build", "directional_fields")
        stage(stage_dir, wheels, args.platforms, versions)
        subprocess.run(tool + ["validate", stage_dir, "--valid-tags", args.valid_tags], check=True)
        out = os.path.join(ROOT, "build", "zips-py" + python.replace(".", ""))
        shutil.rmtree(out, ignore_errors=True)
        os.makedirs(out)
        subprocess.run(tool + ["build", "--source-dir", stage_dir, "--output-dir", out,
                               "--valid-tags", args.valid_tags, "--split-platforms"], check=True)
        zips = sorted(f for f in os.listdir(out) if f.endswith(".zip"))
        if len(zips) != len(args.platforms):
            sys.exit(f"expected {len(args.platforms)} zips for Python {python}, built {zips}")
        tag = "py" + python.replace(".", "")
        for z in zips:
            name = re.sub(r"-([a-z]+_[a-z0-9]+)\.zip$", rf"-{tag}-\1.zip", z)
            shutil.move(os.path.join(out, z), os.path.join(args.output_dir, name))
            subprocess.run(tool + ["validate", os.path.join(args.output_dir, name), "--valid-tags", args.valid_tags],
                           check=True)
            built.append(name)
    for z in built:
        size = os.path.getsize(os.path.join(args.output_dir, z)) / 2 ** 20
        print(f"built {os.path.join(args.output_dir, z)} ({size:.0f} MB)")

if __name__ == "__main__":
    main()
