# Peer checks against LIGGGHTS 3.8.0 (Debian package `liggghts`); see README.md.
# They fail, rather than skip, when LIGGGHTS is missing: the check is part of verification.
set(TETRAGEL_PEER_PYTHON /usr/bin/python3)
set(TETRAGEL_PEER_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/run_peer.py)

function(tetragel_add_peer_case name case)
  # tetragel against LIGGGHTS: rebound velocities and spins within 1% of their scales.
  add_test(NAME peer_liggghts_${name}
           COMMAND ${TETRAGEL_PEER_PYTHON} ${TETRAGEL_PEER_SCRIPT} --case ${case}
                   --solver $<TARGET_FILE:tetragel-solver>)
  # liggghts_replica.py against LIGGGHTS to round-off: the conventions README.md documents are
  # the ones LIGGGHTS runs, and the deck and the scene JSON describe the same scene.
  add_test(NAME peer_liggghts_replica_${name}
           COMMAND ${TETRAGEL_PEER_PYTHON} ${TETRAGEL_PEER_SCRIPT} --case ${case} --replica)
  set_tests_properties(peer_liggghts_${name} peer_liggghts_replica_${name} PROPERTIES
                       LABELS "verification;peer" TIMEOUT 300)
endfunction()

tetragel_add_peer_case(sphere_wall A)
tetragel_add_peer_case(two_spheres B)

# The check must be able to fail: the replica with one convention changed (normal force clamped
# at zero, a common alternative; 4.7x the tolerance in case A) has to be reported as a mismatch.
add_test(NAME peer_liggghts_detects_convention_change
         COMMAND ${TETRAGEL_PEER_PYTHON} ${TETRAGEL_PEER_SCRIPT} --case A --replica
                 --variant limit_force --tolerance 0.01)
set_tests_properties(peer_liggghts_detects_convention_change PROPERTIES
                     LABELS "verification;peer" TIMEOUT 300
                     PASS_REGULAR_EXPRESSION "FAIL: components outside tolerance")
