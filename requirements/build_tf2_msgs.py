"""Build tf2_msgs (TFMessage only) into a venv that has the ROS 2 Kilted PyPI wheels, which have no tf2_msgs.

``./dev`` runs this once after installing the venv (best effort: without a C/C++ compiler it says so and the
twin goes on without live ``/tf_static``; the recorder writes ``/tf_static`` into bags in any case). It runs
what ``rosidl_generate_interfaces`` would (that CMake route needs ament_cmake and
rosidl_default_generators, which have no wheels): the rosidl generator wheels' Python entry points
(rosidl_adapter, rosidl_generator_type_description, rosidl_generator_c, the introspection, Fast-CDR and
dispatch C type supports, rosidl_generator_py) on the ``.msg`` shipped in
``skewwind_ros/bag/interfaces/tf2_msgs``, then gcc/g++ against the wheels' headers and libraries. The
libraries go to ``<venv>/lib`` (where the type-support dispatcher finds the wheels' own), the Python package
to site-packages. Measured on the 2-core box: generation 1.9 s, compilation 4.5 s.

usage: python build_tf2_msgs.py [VENV]     (exit 0 built or already importable, 1 failed)
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time

PKG = "tf2_msgs"
DEPS = ("geometry_msgs", "std_msgs", "builtin_interfaces")
MSG = Path(__file__).resolve().parents[1] / "skewwind_ros" / "bag" / "interfaces" / PKG / "msg" / "TFMessage.msg"
TYPESUPPORTS = ("rosidl_typesupport_fastrtps_c", "rosidl_typesupport_introspection_c", "rosidl_typesupport_c")


def _generate(venv: Path, out: Path) -> None:
    # imported here: this script runs with the venv's interpreter, where the generator wheels are
    from rosidl_adapter import convert_to_idl
    from rosidl_generator_c import generate_c
    from rosidl_generator_py.generate_py_impl import generate_py
    from rosidl_generator_type_description import generate_type_hash
    import rosidl_typesupport_c
    import rosidl_typesupport_fastrtps_c
    import rosidl_typesupport_introspection_c

    share = venv / "share"
    src = out / "src"
    (src / "msg").mkdir(parents=True)
    shutil.copy(MSG, src / "msg")
    idl = out / "idl"
    convert_to_idl(src, PKG, Path("msg/TFMessage.msg"), idl)

    def args(name: str, sub: str, template: str) -> str:
        a = {"package_name": PKG, "output_dir": str(out / sub / PKG),
             "template_dir": str(share / template / "resource"), "idl_tuples": [f"{idl}:msg/TFMessage.idl"],
             "target_dependencies": [],
             "type_description_tuples": [f"msg/TFMessage.idl:{out / 'json' / PKG / 'msg' / 'TFMessage.json'}"],
             "include_paths": [f"{d}:{share / d}" for d in DEPS]}
        f = out / f"{name}.json"
        f.write_text(json.dumps(a))
        return str(f)

    generate_type_hash(args("td", "json", "rosidl_generator_type_description"))
    generate_c(args("c", "c", "rosidl_generator_c"))
    rosidl_typesupport_introspection_c.generate_c(args("ti", "ti", "rosidl_typesupport_introspection_c"))
    rosidl_typesupport_fastrtps_c.generate_typesupport_fastrtps_c(args("tf", "tf", "rosidl_typesupport_fastrtps_c"))
    rosidl_typesupport_c.generate_c(args("tc", "tc", "rosidl_typesupport_c"), list(TYPESUPPORTS[:2]))
    generate_py(args("py", "py", "rosidl_generator_py"), list(TYPESUPPORTS))
    for sub, gen in (("c", "rosidl_generator_c"), ("ti", "rosidl_typesupport_introspection_c"),
                     ("tf", "rosidl_typesupport_fastrtps_c")):  # CMake's configure_file of the headers
        text = (share / gen / "resource" / f"{gen}__visibility_control.h.in").read_text()
        (out / sub / PKG / "msg" / f"{gen}__visibility_control.h").write_text(
            text.replace("@PROJECT_NAME@", PKG).replace("@PROJECT_NAME_UPPER@", PKG.upper()))


def _compile(venv: Path, out: Path) -> None:
    import numpy  # the Python extension's headers

    lib = venv / "lib"
    inc = [f"-I{venv / 'include'}", *(f"-I{d}" for d in sorted((venv / "include").iterdir()) if d.is_dir()),
           f"-I{out / 'c'}", f"-I{out / 'ti'}", f"-I{out / 'tf'}"]
    py = [f"-I{sysconfig.get_paths()['include']}", f"-I{numpy.get_include()}"]
    link = [f"-L{lib}", f"-Wl,-rpath,{lib}"]
    build = out / "lib"
    build.mkdir()

    def cc(tool: str, srcs: list[Path], target: Path, libs: list[str], extra: tuple[str, ...] = ()) -> None:
        cmd = [tool, *(["-std=c++17"] if tool == "g++" else []), "-O1", "-fPIC", "-shared", *inc, *extra,
               *map(str, srcs), "-o", str(target), f"-L{build}", *link, *(f"-l{x}" for x in libs)]
        subprocess.run(cmd, check=True, capture_output=True, text=True)

    g = out
    cc("gcc", sorted((g / "c" / PKG / "msg" / "detail").glob("*.c")), build / f"lib{PKG}__rosidl_generator_c.so",
       [f"{d}__rosidl_generator_c" for d in DEPS] + ["rosidl_runtime_c", "rcutils"])
    cc("gcc", sorted((g / "ti" / PKG / "msg" / "detail").glob("*.c")),
       build / f"lib{PKG}__rosidl_typesupport_introspection_c.so",
       [f"{PKG}__rosidl_generator_c", "geometry_msgs__rosidl_typesupport_introspection_c", "rosidl_runtime_c"])
    cc("g++", sorted((g / "tf" / PKG / "msg" / "detail").glob("*.cpp")),
       build / f"lib{PKG}__rosidl_typesupport_fastrtps_c.so",
       [f"{PKG}__rosidl_generator_c", "geometry_msgs__rosidl_typesupport_fastrtps_c",
        "geometry_msgs__rosidl_generator_c", "rosidl_typesupport_fastrtps_c", "rosidl_runtime_c", "fastcdr",
        "rcutils"])
    cc("g++", sorted((g / "tc" / PKG / "msg").glob("*.cpp")), build / f"lib{PKG}__rosidl_typesupport_c.so",
       [f"{PKG}__rosidl_generator_c", "rosidl_typesupport_c", "rosidl_runtime_c", "rcutils"])
    cc("gcc", [g / "py" / PKG / "msg" / "_tf_message_s.c"], build / f"lib{PKG}__rosidl_generator_py.so",
       [f"{PKG}__rosidl_generator_c", "geometry_msgs__rosidl_generator_py", "geometry_msgs__rosidl_generator_c",
        "rosidl_runtime_c"], tuple(py))
    pkg = out / "site" / PKG
    (pkg / "msg").mkdir(parents=True)
    for f in (g / "py" / PKG / "msg").glob("*.py"):
        shutil.copy(f, pkg / "msg")
    (pkg / "__init__.py").write_text("")
    ext = sysconfig.get_config_var("EXT_SUFFIX")
    for ts in TYPESUPPORTS:
        cc("gcc", [g / "py" / PKG / f"_{PKG}_s.ep.{ts}.c"], pkg / f"{PKG}_s__{ts}{ext}",
           [f"{PKG}__rosidl_generator_py", f"{PKG}__{ts}", f"{PKG}__rosidl_generator_c", "rosidl_runtime_c"],
           tuple(py))
    for f in build.glob("*.so"):  # install: libraries beside the wheels' own, the package in site-packages
        shutil.copy(f, lib / f.name)
    site = Path(sysconfig.get_paths()["purelib"])
    shutil.rmtree(site / PKG, ignore_errors=True)
    shutil.copytree(pkg, site / PKG)


def main(argv: list[str]) -> int:
    venv = Path(argv[1] if len(argv) > 1 else sys.prefix).resolve()
    probe = subprocess.run([str(venv / "bin" / "python"), "-c", "from tf2_msgs.msg import TFMessage"],
                           capture_output=True)
    if probe.returncode == 0:
        return 0
    if os.path.realpath(sys.prefix) != str(venv):  # run with the venv's own interpreter
        return subprocess.run([str(venv / "bin" / "python"), __file__, str(venv)]).returncode
    for tool in ("gcc", "g++"):
        if shutil.which(tool) is None:
            print(f"build_tf2_msgs: no {tool}: tf2_msgs not built", file=sys.stderr)
            return 1
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="tf2_msgs_") as d:
        out = Path(d)
        try:
            _generate(venv, out)
            t1 = time.perf_counter()
            _compile(venv, out)
        except subprocess.CalledProcessError as exc:
            print(f"build_tf2_msgs: {exc.cmd[0]} failed: {' '.join(exc.stderr.split())[:300]}", file=sys.stderr)
            return 1
        except Exception as exc:  # noqa: BLE001 - a generator that changed: say so, set-up goes on
            print(f"build_tf2_msgs: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 1
    t2 = time.perf_counter()
    probe = subprocess.run([str(venv / "bin" / "python"), "-c", "from tf2_msgs.msg import TFMessage"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        print(f"build_tf2_msgs: built but not importable: {probe.stderr.strip().splitlines()[-1:]}",
              file=sys.stderr)
        return 1
    print(f"build_tf2_msgs: tf2_msgs built (generate {t1 - t0:.1f} s, compile {t2 - t1:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
