//! Reading design surfaces (OBJ via tobj, STL via stl_io) and writing OBJ; input validation.
