# a stray flow entry: yaml-cpp reads it as endless empty documents
,
