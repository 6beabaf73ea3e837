# Log lines of a job: to stderr (stdout carries only results: the metrics tables) and to
# <run dir>/odofuse.log. The console format is short; the file keeps timestamps.
version: 1
formatters:
  console:
    format: '%(name)s: %(levelname)s: %(message)s'
  file:
    format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
handlers:
  console:
    class: logging.StreamHandler
    formatter: console
    stream: ext://sys.stderr
  file:
    class: logging.FileHandler
    formatter: file
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
root:
  level: INFO
  handlers: [console, file]
disable_existing_loggers: false
# third-party chatter at INFO (pandas' numexpr announces its thread count) stays out
loggers:
  numexpr:
    level: WARNING
