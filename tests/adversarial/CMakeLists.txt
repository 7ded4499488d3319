# Quick subset of the adversarial scene suite of issue 6 (bench/adversarial.py; the full suite
# and its table are in bench/README.md): 480x360 images, 8 calibration views, 12 test frames
# per scene, measured through the `gonio` command line. Needs the `gonio` and `adversarial`
# executables: `ninja -C build gonio adversarial`.
if(NOT GONIO_BUILD_BENCH)
  return()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)

function(gonio_adversarial_test name)
  add_test(NAME adversarial.${name}
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/bench/adversarial.py
                   --build ${PROJECT_BINARY_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/${name}
                   --size 480x360 --frames 12 --calib-frames 8 ${ARGN})
  set_tests_properties(adversarial.${name} PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77
                       LABELS adversarial)
endfunction()

# Faults that today's statuses must already refuse, or answer right: 0 wrong ok, every
# frame's status one its fault allows.
gonio_adversarial_test(faults
  --scenes clean,two_boards,other_board,scaled_board,mirrored,hand,underexposed,leaving_view)

# The camera moved after calibration: calibration_mismatch on every frame after the move, the
# alarm within 10 frames.
gonio_adversarial_test(moved_camera --scenes shift_1px,shift_2px,roll_0.3deg)

# One sign for every calibration of the edge-on rig (issue 6, finding 1), the documented rule's
# (before it, seeds 1 and 3 came out negated at this size).
gonio_adversarial_test(edge_on_sign --scenes edge_on_seed01,edge_on_seed02,edge_on_seed03)
