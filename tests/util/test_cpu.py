"""cpu_fields: the first processor's block of /proc/cpuinfo, tab-padded keys stripped."""

from aepilco_sym.util.cpu import cpu_fields


def test_cpu_fields_reads_the_first_processor_only(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\ncpu family\t: 26\nmodel\t\t: 2\nmodel name\t: AMD EPYC\n"
                    "flags\t\t: fpu sse2 avx512f\n\nprocessor\t: 1\nmodel name\t: other\n")
    assert cpu_fields(info) == {"processor": "0", "cpu family": "26", "model": "2",
                                "model name": "AMD EPYC", "flags": "fpu sse2 avx512f"}


def test_cpu_fields_is_empty_where_there_is_no_cpuinfo(tmp_path):
    assert cpu_fields(tmp_path / "absent") == {}
