"""Compiling the C hosts of this folder (the tests and bench/bench_cranktrain.py use it)."""
import shutil
import subprocess
from pathlib import Path

HERE = Path(__file__).parent


def compile_host(name: str, out_dir: Path) -> Path | None:
    """``out_dir/<name>`` built from ``<name>.c`` (gcc, C99, warnings as errors), or None
    without gcc; raises RuntimeError with the compiler's output when it fails."""
    import fmpy
    gcc = shutil.which("gcc")
    if gcc is None:
        return None
    exe = Path(out_dir) / name
    p = subprocess.run([gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror",
                        f"-I{Path(fmpy.__file__).parent / 'c-code'}", str(HERE / f"{name}.c"), "-o", str(exe),
                        "-ldl", "-lm"], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(p.stderr)
    return exe
