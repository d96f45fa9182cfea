// The instruction-set paths, one line each. Everything that lists them
// expands this file: the Isa enum (kernels/kernels.h), isa_name() and the
// dispatch tables (kernels/dispatch.cpp), the per-path kernel declarations
// (kernels/kernel-table.h), the xsimd architecture aliases (kernels/simd.h),
// the extern templates of kernels/f32-*.h, the FMA-peak probes of the
// benchmarks, and kernels/CMakeLists.txt, which generates the units <unit>-<id>.cpp
// of every xsimd path of the target's CPU family (kernels/kernel-unit.cpp.in) and
// compiles them with the path's flags. docs/isa.md says how to add a path.
//
// DFP_ISA_PATH(id, name, family, arch, flags, lanes, registers, generated)
//   id         Isa::id; the kernels <op>__id in the units <unit>-id.cpp
//   name       what isa_name() returns and DFP_ISA takes
//   family     which targets build it: portable (all; plain C++), x86, aarch64
//   arch       the xsimd architecture its units instantiate the kernel templates
//              for (void for portable code)
//   flags      the compile flags of its units
//   lanes      floats per vector; registers: vector registers (the generator's
//              register tiles)
//   generated  gen: codegen/dfp-codegen writes kernel sets for the path
//              (docs/codegen.md); none: the generic set serves it
// An includer that needs only the first five takes the rest as `...`.
// In increasing order of preference: the default path is the last one the
// CPU supports. Never renumber: Isa values are indices of this list.
//
// kernels/CMakeLists.txt reads this file with a regular expression: one entry
// per line, from the start of the line, name and flags in double quotes.
DFP_ISA_PATH(scalar, "scalar", portable, void, "", 1, 16, none)
DFP_ISA_PATH(sse42, "sse4.2", x86, xsimd::sse4_2, "-msse4.2", 4, 16, none)
DFP_ISA_PATH(avx2, "avx2", x86, xsimd::fma3<xsimd::avx2>, "-mavx2 -mfma", 8, 16, gen)
DFP_ISA_PATH(avx512, "avx512", x86, xsimd::avx512bw, "-mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma", 16, 32, gen)
DFP_ISA_PATH(neon, "neon", aarch64, xsimd::neon64, "", 4, 32, gen)
