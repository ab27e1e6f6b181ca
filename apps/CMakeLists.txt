# command-line programs of the motion core
