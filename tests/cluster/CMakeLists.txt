# The cluster path on one machine: deploy/copy-model.sh and deploy/launch-cluster.sh on hosts
# made of network namespaces (cluster_test.sh; needs root, ip, unshare, rsync and mpirun).
# Label: cluster. It fails, never skips, when the namespaces cannot be made.
add_test(NAME cluster_netns_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cluster_netns_test PROPERTIES LABELS cluster TIMEOUT 600)
