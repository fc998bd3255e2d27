# Writes OUT, a C++ file defining nacre::embedded::VAR as the text of IN (a raw string literal).
file(READ ${IN} content)
string(LENGTH "${content}" len)
# Split into chunks: compilers limit the length of one string literal.
set(chunks "")
set(pos 0)
while(pos LESS len)
  string(SUBSTRING "${content}" ${pos} 8000 piece)
  string(APPEND chunks "R\"nacre_embed(${piece})nacre_embed\"\n")
  math(EXPR pos "${pos} + 8000")
endwhile()
file(WRITE ${OUT} "// Generated from ${IN}; do not edit.\nnamespace nacre::embedded {\nextern const char* const ${VAR};\nconst char* const ${VAR} =\n${chunks};\n}  // namespace nacre::embedded\n")
