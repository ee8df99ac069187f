# Filters ctest's output (tools/setup/test.sh): a test that is "Not Run" because a fixture step it requires failed
# prints three lines in ctest's log and one more in its closing list; this folds them into one line per failed
# fixture step at the end, so that one cause is not hidden among dozens of identical lines. Everything else passes
# through unchanged (ctest's exit status is kept by the caller's pipefail).
/^ *Start +[0-9]+: / {
  if (held != "") print held
  held = $0
  next
}
/^Failed test dependencies: / {
  dep = substr($0, length("Failed test dependencies: ") + 1)
  held = ""
  skip = 1
  next
}
skip && /\*\*\*Not Run/ {
  if (!(dep in count)) order[++ndeps] = dep
  count[dep]++
  skip = 0
  next
}
/^[ \t]+[0-9]+ - .* \(Not Run\)$/ { next }
{
  if (held != "") { print held; held = "" }
  skip = 0
  print
  fflush()
}
END {
  if (held != "") print held
  for (i = 1; i <= ndeps; i++)
    printf "%d tests were not run because the fixture step they require failed: %s (its output is above)\n", count[order[i]], order[i]
}
