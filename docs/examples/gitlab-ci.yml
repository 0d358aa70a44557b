# hilrig on GitLab CI: copy to .gitlab-ci.yml. See docs/ci.md for what each runner set-up gives.
# The job runs the README's test command; the vcan group goes through tools/vm-run's VM,
# under KVM where /dev/kvm is passed in, under TCG otherwise.
test:
  image: python:3.11-bookworm
  timeout: 90m
  variables:
    CI: "true"
    HILRIG_JUNIT_DIR: runs/junit
  cache:
    key:
      files: [pyproject.toml]
    paths: [.venv, .cache/vm]
  script:
    - ls -l /dev/kvm || echo "no /dev/kvm in this job: the VM runs under TCG"
    - .ci/run
    - tools/rig --junit runs/junit/rig.xml
  artifacts:
    when: always
    paths: [runs/]
    reports:
      junit: runs/junit/*.xml
