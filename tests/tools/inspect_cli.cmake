# cmake -DINSPECT=dfp-inspect -DMODEL=tiny.dfp -P inspect_cli.cmake
# dfp-inspect prints, under each graph block's ops, the tensors each op reads
# (relative to the block's prefix) with their shapes.
include("${CMAKE_CURRENT_LIST_DIR}/cli.cmake")

run(0 "${INSPECT}" "${MODEL}")
expect_in("${out}" "\ngraph ("
          "Linear(fc1.) -> Gelu -> Linear(fc2.)\n      Linear reads fc1.weight [128, 9] fc1.bias [128]\n"
          "      Linear reads attn.in_proj_weight [192, 64] attn.in_proj_bias [192]\n"
          "      Linear reads adaLN_modulation.1.weight [576, 64] adaLN_modulation.1.bias [576]\n"
          "      Embedding reads weight [1, 128]\n")
