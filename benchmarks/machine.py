"""What machine a benchmark ran on: the CPU model every speed figure names."""

from __future__ import annotations

import platform


def _cpuinfo() -> dict[str, str]:
    """The first processor's fields of ``/proc/cpuinfo`` (empty where there is none)."""
    fields: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if not line.strip():
                    break
                key, _, value = line.partition(":")
                fields[key.strip()] = value.strip()
    except OSError:
        pass
    return fields


def cpu_model() -> str:
    """The CPU's model name from ``/proc/cpuinfo`` (else what ``platform`` knows)."""
    return _cpuinfo().get("model name") or platform.processor() or platform.machine()


def cpu_detail() -> str:
    """What tells CPUs of one model name apart: family and model numbers, the widest vector
    extension, and LLVM's name for the CPU that Numba compiles for, e.g. "family 25 model 1,
    AVX2, LLVM znver3" (VMs report "AMD EPYC" or "Intel(R) Xeon(R) Processor" for whole
    generations)."""
    info = _cpuinfo()
    parts = []
    if "cpu family" in info and "model" in info:
        parts.append(f"family {info['cpu family']} model {info['model']}")
    flags = set(info.get("flags", "").split())
    vector = next(
        (
            name
            for flag, name in (("avx512f", "AVX-512"), ("avx2", "AVX2"), ("avx", "AVX"))
            if flag in flags
        ),
        None,
    )
    if vector:
        parts.append(vector)
    try:
        import llvmlite.binding as llvm

        parts.append(f"LLVM {llvm.get_host_cpu_name()}")
    except ImportError:
        pass
    return ", ".join(parts)
