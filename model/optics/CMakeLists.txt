# model/optics: see README.md in this folder.
nacre_add_library(nacre_optics SOURCES fresnel.cpp thin_film.cpp medium.cpp materials.cpp
                  PUBLIC_LIBS nacre_core nacre_spectra)
# The tables of data/optical_constants, compiled in so the tools need no data folder at run time.
set(optics_data ${CMAKE_SOURCE_DIR}/data/optical_constants)
nacre_embed_text(nacre_optics optics_al_mcpeak2015 ${optics_data}/Al_McPeak2015.csv)
nacre_embed_text(nacre_optics optics_ag_mcpeak2015 ${optics_data}/Ag_McPeak2015.csv)
nacre_embed_text(nacre_optics optics_cu_mcpeak2015 ${optics_data}/Cu_McPeak2015.csv)
nacre_embed_text(nacre_optics optics_fe2o3_querry1985_o ${optics_data}/Fe2O3_hematite_Querry1985_o.csv)
