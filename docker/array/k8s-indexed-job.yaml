# SPDX-License-Identifier: MIT
# A Kubernetes Indexed Job: one pod per job file of the manifest. Kubernetes sets
# JOB_COMPLETION_INDEX in each pod; `bluenoise run-one --manifest` picks that line. The result
# JSON is committed with no-replace next to the outputs, so a pod retried after it committed
# exits 0 without sampling again. Exit codes (config/README.md): 75 (disk full, SIGTERM) and 74
# (I/O) are worth retrying; 64 (usage), 65/66 (bad job or mesh), 70 (a bug), 73 (cannot create
# an output) and 124 (timeout) are not, so podFailurePolicy fails the index at once on them
# (tests/test_run_one.cpp checks this list against service/src/failure.cpp).
#
#   kubectl apply -f k8s-indexed-job.yaml
#
# The volume "bluenoise-data" holds manifest.txt, jobs/, meshes/ and receives outputs/.
apiVersion: batch/v1
kind: Job
metadata:
  name: bluenoise-array
spec:
  completionMode: Indexed
  completions: 3          # = number of jobs in the manifest
  parallelism: 3
  backoffLimitPerIndex: 2
  podFailurePolicy:
    rules:
      - action: FailIndex # a retry cannot help
        onExitCodes:
          containerName: bluenoise
          operator: In
          values: [64, 65, 66, 70, 73, 124]
  template:
    spec:
      restartPolicy: Never
      securityContext:
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: bluenoise
          image: bluenoise:latest
          command: ["bluenoise", "run-one",
                    "--manifest", "/data/manifest.txt",
                    "--input-root", "/data/meshes",
                    "--output-root", "/data/outputs"]
          resources:
            requests: { cpu: "2", memory: 2Gi }
            limits: { memory: 4Gi }
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: bluenoise-data
