# girth eval on Kubernetes: one Indexed Job runs the n slices of the frame list in parallel
# (JOB_COMPLETION_INDEX is the slice i of `--shard i/n`), a second Job merges their JSON into
# exactly the document one unsharded run writes (timings aside).
#
#   kubectl apply -f examples/eval-k8s-job.yaml     # both Jobs; the merge waits for the shards
#   kubectl wait --for=condition=complete job/girth-eval-merge --timeout=3h
#   kubectl logs job/girth-eval-merge               # the markdown table
#
# Assumptions to adapt: an image with `girth` on PATH and the repository's grippers/ at /girth
# (build it from this repository: `cargo build --release`), and a ReadWriteMany volume claim
# `girth-data` holding the data set at /data/set (made with
# `girth scene generate --scenes 200 --seed 9000 --out /data/set`) and a results folder.
# `completions` and `parallelism` are n; keep SHARDS equal to them.
apiVersion: batch/v1
kind: Job
metadata:
  name: girth-eval-shards
  labels: {app: girth-eval, step: shards}
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 2
  template:
    metadata:
      labels: {app: girth-eval, step: shards}
    spec:
      restartPolicy: Never
      containers:
        - name: eval
          image: girth:latest
          env:
            - {name: SHARDS, value: "8"}
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p /data/results &&
              girth eval /data/set --gripper /girth/grippers/franka_hand.urdf
              --validate --ranker girth --seed 9000 --jobs 2
              --shard ${JOB_COMPLETION_INDEX}/${SHARDS}
              --json /data/results/shard-${JOB_COMPLETION_INDEX}.json
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: girth-data}
---
# The merge: waits until all n shard files are there, then writes the JSON and the markdown
# table. `girth eval merge` refuses shards of different configs, a slice twice or a missing
# slice, so a half-finished or mixed-up results folder is an error, never a wrong figure.
apiVersion: batch/v1
kind: Job
metadata:
  name: girth-eval-merge
  labels: {app: girth-eval, step: merge}
spec:
  backoffLimit: 0
  activeDeadlineSeconds: 10800
  template:
    metadata:
      labels: {app: girth-eval, step: merge}
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: girth:latest
          env:
            - {name: SHARDS, value: "8"}
          command: ["/bin/sh", "-c"]
          args:
            - >-
              until [ "$(ls /data/results/shard-*.json 2>/dev/null | wc -l)" -ge "$SHARDS" ];
              do sleep 10; done &&
              girth eval merge /data/results/shard-*.json
              --json /data/results/eval.json --markdown /data/results/eval.md &&
              cat /data/results/eval.md
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: girth-data}
