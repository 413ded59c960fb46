# CLI smoke test of `facsmap render` and `animate`: the synthetic demo rig, a few small frames and a contact sheet,
# checked to exist, to be PNGs of the asked size, to leave no temporary file, and, where a render cannot be
# completed, to leave --out as it was. Run by ctest:
#   cmake -DFACSMAP=<exe> -DWORK=<dir> -P render_smoke.cmake
if(NOT FACSMAP OR NOT WORK)
  message(FATAL_ERROR "pass -DFACSMAP=... -DWORK=...")
endif()
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()

# PNG width and height are big-endian u32 at bytes 16 and 20 of the IHDR chunk.
function(check_png file width height)
  if(NOT EXISTS "${file}")
    message(FATAL_ERROR "missing ${file}")
  endif()
  file(READ "${file}" head LIMIT 24 HEX)
  string(SUBSTRING "${head}" 0 16 signature)
  if(NOT signature STREQUAL "89504e470d0a1a0a")
    message(FATAL_ERROR "${file} is not a PNG (${signature})")
  endif()
  string(SUBSTRING "${head}" 32 8 w)
  string(SUBSTRING "${head}" 40 8 h)
  math(EXPR w "0x${w}")
  math(EXPR h "0x${h}")
  if(width AND NOT (w EQUAL width AND h EQUAL height))
    message(FATAL_ERROR "${file} is ${w}x${h}, expected ${width}x${height}")
  endif()
endfunction()

run("${FACSMAP}" demo --out "${WORK}/demo" --recipe happiness --fps 2)
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --recipe happiness --size 96x64 --fps 3 --view turntable
    --out "${WORK}/frames")
file(GLOB frames "${WORK}/frames/frame_*.png")
list(LENGTH frames count)
if(count LESS 4)
  message(FATAL_ERROR "expected at least 4 frames, got ${count}")
endif()
check_png("${WORK}/frames/frame_00000.png" 96 64)
# A tracker's weights, by the source's shape names and by AU: one still frame each; a jaw opened by the shape differs
# from the rest pose, and AU26 (jawOpen at 0.5 in the ICT table) equals jawOpen at 0.5.
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --weights jawOpen=0.5 --size 64x64 --out "${WORK}/w_shape")
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --weights AU26=1 --size 64x64 --out "${WORK}/w_au")
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --weights jawOpen=0 --size 64x64 --out "${WORK}/w_rest")
check_png("${WORK}/w_shape/frame_00000.png" 64 64)
file(MD5 "${WORK}/w_shape/frame_00000.png" shape_md5)
file(MD5 "${WORK}/w_au/frame_00000.png" au_md5)
file(MD5 "${WORK}/w_rest/frame_00000.png" rest_md5)
if(NOT shape_md5 STREQUAL au_md5)
  message(FATAL_ERROR "--weights AU26=1 and jawOpen=0.5 differ")
endif()
if(shape_md5 STREQUAL rest_md5)
  message(FATAL_ERROR "--weights jawOpen=0.5 renders the rest pose")
endif()
# Both rasterisers from the CLI (what they draw is compared in tests/engine/render_test.cpp): the compute one writes a
# frame of the asked size that differs from the graphics pipeline's (no MSAA at the silhouette); graphics is what
# auto picks for the small demo rig.
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --weights jawOpen=0.5 --size 64x64 --rasterizer compute
    --out "${WORK}/w_compute")
check_png("${WORK}/w_compute/frame_00000.png" 64 64)
file(MD5 "${WORK}/w_compute/frame_00000.png" compute_md5)
if(compute_md5 STREQUAL shape_md5)
  message(FATAL_ERROR "--rasterizer compute drew what the graphics pipeline drew, bit for bit: was it used?")
endif()
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --weights jawOpen=0.5 --size 64x64 --rasterizer graphics
    --out "${WORK}/w_graphics")
file(MD5 "${WORK}/w_graphics/frame_00000.png" graphics_md5)
if(NOT graphics_md5 STREQUAL shape_md5)
  message(FATAL_ERROR "--rasterizer graphics differs from auto on the small demo rig")
endif()
# Compact frames (8 bytes a vertex) through the compute rasteriser: a frame of the asked size, not the rest pose; with
# --rasterizer graphics refused before any work (exit 1, one line naming the option, no --out).
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --weights jawOpen=0.5 --size 64x64 --vertex-format compact
    --out "${WORK}/w_compact")
check_png("${WORK}/w_compact/frame_00000.png" 64 64)
file(MD5 "${WORK}/w_compact/frame_00000.png" compact_md5)
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --weights jawOpen=0 --size 64x64 --vertex-format compact
    --out "${WORK}/w_compact_rest")
file(MD5 "${WORK}/w_compact_rest/frame_00000.png" compact_rest_md5)
if(compact_md5 STREQUAL compact_rest_md5)
  message(FATAL_ERROR "--vertex-format compact renders jawOpen=0.5 as the rest pose")
endif()
execute_process(COMMAND "${FACSMAP}" render "${WORK}/demo/rig.facsrig" --weights jawOpen=0.5 --size 64x64
                        --vertex-format compact --rasterizer graphics --out "${WORK}/w_refused"
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "--vertex-format compact" OR EXISTS "${WORK}/w_refused")
  message(FATAL_ERROR "compact frames with the graphics pipeline were not refused (${rc}): ${err}")
endif()
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --contact-sheet --size 48x48 --out "${WORK}/sheet")
check_png("${WORK}/sheet/contact_sheet.png" "" "")
file(GLOB temporaries "${WORK}/frames/*.tmp-*" "${WORK}/sheet/*.tmp-*")
if(temporaries)
  message(FATAL_ERROR "temporary files left: ${temporaries}")
endif()
# --mp4 with Debian's ffmpeg (scripts/setup.sh installs it): the video decodes, as H.264 of the frames' size, with as
# many frames as the PNGs beside it (ffprobe counts them by decoding).
find_program(FFPROBE ffprobe)
if(NOT FFPROBE)
  message(FATAL_ERROR "ffprobe (Debian: ffmpeg) is not installed: scripts/setup.sh installs it")
endif()
run("${FACSMAP}" render "${WORK}/demo/rig.facsrig" --recipe happiness --size 96x64 --fps 3 --mp4 --out "${WORK}/video")
file(GLOB video_frames "${WORK}/video/frame_*.png")
list(LENGTH video_frames png_count)
execute_process(COMMAND "${FFPROBE}" -v error -count_frames -select_streams v:0
                        -show_entries stream=codec_name,width,height,nb_read_frames -of default=noprint_wrappers=1
                        "${WORK}/video/happiness.mp4"
                RESULT_VARIABLE rc OUTPUT_VARIABLE probe ERROR_VARIABLE probe_err)
if(NOT rc EQUAL 0 OR NOT probe MATCHES "codec_name=h264" OR NOT probe MATCHES "width=96" OR NOT probe MATCHES
   "height=64" OR NOT probe MATCHES "nb_read_frames=${png_count}\n")
  message(FATAL_ERROR "happiness.mp4 (${png_count} PNG frames) as ffprobe decodes it (rc ${rc}):\n${probe}${probe_err}")
endif()
message(STATUS "happiness.mp4: ${png_count} frames, 96x64, h264, decoded by ffprobe")
# `animate` writes mesh frames, staged like the render's.
run("${FACSMAP}" animate "${WORK}/demo/rig.facsrig" --recipe happiness --fps 2 --out "${WORK}/meshes")
file(GLOB meshes "${WORK}/meshes/*.obj")
list(LENGTH meshes count)
if(count LESS 2)
  message(FATAL_ERROR "expected at least 2 mesh frames, got ${count}")
endif()
# A render that cannot be completed leaves --out as it was: a directory stands where frame 1 would go, so the
# frames are staged, the move is refused, and frame 0 does not appear either.
file(MAKE_DIRECTORY "${WORK}/blocked/frame_00001.png")
execute_process(COMMAND "${FACSMAP}" render "${WORK}/demo/rig.facsrig" --recipe happiness --size 32x32 --fps 3
                --out "${WORK}/blocked" RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "frame_00001.png")
  message(FATAL_ERROR "a render into a blocked --out was not refused clearly (rc ${rc}): ${err}")
endif()
if(EXISTS "${WORK}/blocked/frame_00000.png")
  message(FATAL_ERROR "a failed render left frame_00000.png in --out")
endif()
file(GLOB staging LIST_DIRECTORIES true "${WORK}/.*partial*")
if(staging)
  message(FATAL_ERROR "staging directories left: ${staging}")
endif()
# Bad input: one line, non-zero exit, nothing written.
execute_process(COMMAND "${FACSMAP}" render "${WORK}/demo/rig.facsrig" --recipe happiness --size 12 --out
                "${WORK}/bad" RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "--size")
  message(FATAL_ERROR "--size 12 was not refused clearly (rc ${rc}): ${err}")
endif()
file(REMOVE_RECURSE "${WORK}")
