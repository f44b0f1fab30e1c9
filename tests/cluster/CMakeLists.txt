# The cluster path on one machine (label cluster, run by deploy/test.sh; root needed). Both fail,
# never skip, when their namespaces or daemons cannot be made.
# cluster_netns_test: deploy/copy-model.sh and deploy/launch-cluster.sh on hosts made of network
# namespaces (ip, unshare, rsync, mpirun).
add_test(NAME cluster_netns_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
# cluster_slurm_test: deploy/slurm-wall.sbatch through a single-node Slurm (slurm-wlm, munge).
add_test(NAME cluster_slurm_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cluster_netns_test cluster_slurm_test PROPERTIES LABELS cluster TIMEOUT 600)
