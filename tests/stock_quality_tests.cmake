# The CI quality subset on stock-renderer inputs: two 96x96 crops of the Mitsuba suite made with
# Mitsuba 3's stock integrators only (tests/data/stock, scripts/mitsuba/SUITE.md: moment(aov(img,
# emission)) frames and an aov G-buffer, in the layout the film writes), at N = 4: the Cornell box's
# light (the stock emission layer: m2 = mean of e^2) and the caustics scene's floor in front of the
# glass sphere (caustic fireflies). `bnr reconstruct` with its defaults, then `bnr analyze`, and
# the per-case bars of issue 11 checked on its JSON.
if(NOT TARGET bnr_cli)
  return()
endif()
set(BNR_STOCK_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data/stock)
set(BNR_STOCK_OUT ${CMAKE_CURRENT_BINARY_DIR}/stock_quality)
set(BNR_STOCK_CHECK ${CMAKE_CURRENT_BINARY_DIR}/bnr_stock_quality_check.cmake)
file(WRITE ${BNR_STOCK_CHECK} [=[
# cmake -DBNR=<bnr> -DDATA=<dir> -DOUT=<dir> -DNAME=<crop> -P bnr_stock_quality_check.cmake
file(MAKE_DIRECTORY ${OUT})
execute_process(COMMAND ${BNR} reconstruct --input ${DATA}/${NAME}_frame_n4.exr --gbuffer ${DATA}/${NAME}_gbuffer.exr
                        --spp 4 -o ${OUT}/${NAME}_out.exr
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "reconstruct failed (${rc}):\n${out}${err}")
endif()
message("${out}${err}")
if(NOT out MATCHES "emission semantics: squared \\(Mitsuba 3 moment layout")
  message(FATAL_ERROR "the stock layout's emission semantics were not recognised")
endif()
execute_process(COMMAND ${BNR} analyze --image ${OUT}/${NAME}_out.exr --input ${DATA}/${NAME}_frame_n4.exr
                        --reference ${DATA}/${NAME}_reference.exr --gbuffer ${DATA}/${NAME}_gbuffer.exr --spp 4
                        --json ${OUT}/${NAME}_analyze.json --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "analyze failed (${rc}):\n${out}${err}")
endif()
file(READ ${OUT}/${NAME}_analyze.json json)
set(failed "")
# bar(region, group, key, lo, hi): lo <= value <= hi
function(bar region group key lo hi)
  string(JSON v ERROR_VARIABLE e GET "${json}" ${region} ${group} ${key})
  if(e)
    set(failed "${failed}\n  ${region}.${group}.${key}: missing (${e})" PARENT_SCOPE)
    return()
  endif()
  if(v LESS lo OR v GREATER hi OR NOT v MATCHES "^[-+0-9.eE]+$")
    set(failed "${failed}\n  ${region}.${group}.${key} = ${v}, not in [${lo}, ${hi}]" PARENT_SCOPE)
  else()
    message("${region}.${group}.${key} = ${v} (bar [${lo}, ${hi}])")
  endif()
endfunction()
bar(all ratio pmse_s1 0 0.85)
bar(all ratio mse 0 1.05)
bar(outside_emitters ratio mse 0.85 1.10)
bar(flat ratio mse 0 1.5)
bar(radiance_edges ratio mse 0 1.5)
bar(gbuffer_edges ratio mse 0 1.25)
bar(all ratio energy_vs_ref_excess -1 0.003)
bar(all image negative_fraction 0 0.001)
if(failed)
  message(FATAL_ERROR "${NAME}: bars not met:${failed}")
endif()
]=])
foreach(crop stock_cornell stock_caustics)
  add_test(NAME quality.${crop} COMMAND ${CMAKE_COMMAND} -DBNR=$<TARGET_FILE:bnr_cli> -DDATA=${BNR_STOCK_DATA}
                                        -DOUT=${BNR_STOCK_OUT} -DNAME=${crop} -P ${BNR_STOCK_CHECK})
  set_tests_properties(quality.${crop} PROPERTIES LABELS "quality" TIMEOUT 300
                       ENVIRONMENT "VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json;BNR_DEVICE=")
endforeach()
