# The sanitizer tree's canaries: a heap overflow, a signed overflow and a leak must
# each be reported (AddressSanitizer, UndefinedBehaviorSanitizer, LeakSanitizer),
# so that tree can never pass because its sanitizers are off or silent.
if(NOT DAG_SANITIZE)
  return()
endif()
add_executable(dag_sanitizer_canary canary.cc)
set(dag_canaries
  overflow "ERROR: AddressSanitizer: heap-buffer-overflow"
  signed "runtime error: signed integer overflow"
  leak "ERROR: LeakSanitizer: detected memory leaks")
while(dag_canaries)
  list(POP_FRONT dag_canaries mistake report)
  add_test(NAME sanitize.reports_${mistake} COMMAND dag_sanitizer_canary ${mistake})
  # Passes when the report is printed (whatever the exit status).
  set_tests_properties(sanitize.reports_${mistake} PROPERTIES
    PASS_REGULAR_EXPRESSION "${report}")
endwhile()
